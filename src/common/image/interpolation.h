// Bilinear interpolation helpers for float images stored row-major. Callers check bounds:
// x in [0, width - 1), y in [0, height - 1).
#pragma once

#include <cmath>

namespace dslam::common {

// The lookups below sit in the innermost loops of tracking and stereo: always inlined (GCC
// otherwise keeps an out-of-line call per sample). Inlining changes no arithmetic.
#if defined(__GNUC__)
#define DSLAM_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define DSLAM_ALWAYS_INLINE inline
#endif

// Intensity and its gradient at one pixel, interleaved so that one bilinear lookup reads
// all three values from the same cache lines (tracking interpolates them together).
// No default member values: a pyramid's texel array is allocated without zeroing
// (ImageLevel), and every producer writes all four fields.
struct alignas(16) Texel {
  float intensity;
  float gx;
  float gy;
  float pad;
};

inline bool InsideForInterpolation(float x, float y, int width, int height, float border = 0.f) {
  return x >= border && y >= border && x < width - 1.f - border && y < height - 1.f - border;
}

DSLAM_ALWAYS_INLINE float InterpolateBilinear(const float* data, int width, float x, float y) {
  const int ix = static_cast<int>(x);
  const int iy = static_cast<int>(y);
  const float dx = x - ix, dy = y - iy;
  const float* p = data + iy * width + ix;
  return (1.f - dy) * ((1.f - dx) * p[0] + dx * p[1]) +
         dy * ((1.f - dx) * p[width] + dx * p[width + 1]);
}

DSLAM_ALWAYS_INLINE Texel InterpolateBilinear(const Texel* data, int width, float x, float y) {
  const int ix = static_cast<int>(x);
  const int iy = static_cast<int>(y);
  const float dx = x - ix, dy = y - iy;
  const Texel* p = data + iy * width + ix;
  const float w00 = (1.f - dx) * (1.f - dy), w01 = dx * (1.f - dy);
  const float w10 = (1.f - dx) * dy, w11 = dx * dy;
  Texel t;
  t.pad = 0.f;
  t.intensity = w00 * p[0].intensity + w01 * p[1].intensity + w10 * p[width].intensity +
                w11 * p[width + 1].intensity;
  t.gx = w00 * p[0].gx + w01 * p[1].gx + w10 * p[width].gx + w11 * p[width + 1].gx;
  t.gy = w00 * p[0].gy + w01 * p[1].gy + w10 * p[width].gy + w11 * p[width + 1].gy;
  return t;
}

}  // namespace dslam::common
