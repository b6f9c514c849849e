#include "enode/mapping/epipolar_stereo.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/image/interpolation.h"

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace dslam::enode {
namespace {

// out[j] = a * I(u0 + j du, v0 + j dv) + b for j < n, bilinear (every sample inside the
// image). Four samples at a time with the same operations as the scalar interpolation, so
// the same values to the bit.
void SampleLine(const float* image, int width, float u0, float v0, float du, float dv, int n,
                float a, float b, float* out) {
  int j = 0;
#ifdef __SSE2__
  const __m128 one = _mm_set1_ps(1.f), va = _mm_set1_ps(a), vb = _mm_set1_ps(b);
  const __m128 vu0 = _mm_set1_ps(u0), vv0 = _mm_set1_ps(v0);
  const __m128 vdu = _mm_set1_ps(du), vdv = _mm_set1_ps(dv);
  alignas(16) int index[4];
  for (; j + 4 <= n; j += 4) {
    const __m128 jf = _mm_cvtepi32_ps(_mm_setr_epi32(j, j + 1, j + 2, j + 3));
    const __m128 x = _mm_add_ps(vu0, _mm_mul_ps(jf, vdu));
    const __m128 y = _mm_add_ps(vv0, _mm_mul_ps(jf, vdv));
    const __m128i ix = _mm_cvttps_epi32(x), iy = _mm_cvttps_epi32(y);
    const __m128 fx = _mm_sub_ps(x, _mm_cvtepi32_ps(ix));
    const __m128 fy = _mm_sub_ps(y, _mm_cvtepi32_ps(iy));
    // iy * width + ix (SSE2 has no 32-bit multiply: per lane).
    alignas(16) int xs[4], ys[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(xs), ix);
    _mm_store_si128(reinterpret_cast<__m128i*>(ys), iy);
    for (int k = 0; k < 4; ++k) index[k] = ys[k] * width + xs[k];
    const float* p0 = image + index[0];
    const float* p1 = image + index[1];
    const float* p2 = image + index[2];
    const float* p3 = image + index[3];
    const __m128 i00 = _mm_setr_ps(p0[0], p1[0], p2[0], p3[0]);
    const __m128 i01 = _mm_setr_ps(p0[1], p1[1], p2[1], p3[1]);
    const __m128 i10 = _mm_setr_ps(p0[width], p1[width], p2[width], p3[width]);
    const __m128 i11 = _mm_setr_ps(p0[width + 1], p1[width + 1], p2[width + 1], p3[width + 1]);
    const __m128 gx = _mm_sub_ps(one, fx), gy = _mm_sub_ps(one, fy);
    const __m128 top = _mm_add_ps(_mm_mul_ps(gx, i00), _mm_mul_ps(fx, i01));
    const __m128 bottom = _mm_add_ps(_mm_mul_ps(gx, i10), _mm_mul_ps(fx, i11));
    const __m128 value = _mm_add_ps(_mm_mul_ps(gy, top), _mm_mul_ps(fy, bottom));
    _mm_storeu_ps(out + j, _mm_add_ps(_mm_mul_ps(va, value), vb));
  }
#endif
  for (; j < n; ++j)
    out[j] = a * common::InterpolateBilinear(image, width, u0 + j * du, v0 + j * dv) + b;
}

// err[i] = sum over k < 5 of (s[i + k] - ref[k])^2 for i < n, summed in k order.
void WindowErrors(const float* s, const float* ref, int n, float* err) {
  int i = 0;
#ifdef __SSE2__
  for (; i + 4 <= n; i += 4) {
    __m128 e = _mm_setzero_ps();
    for (int k = 0; k < 5; ++k) {
      const __m128 d = _mm_sub_ps(_mm_loadu_ps(s + i + k), _mm_set1_ps(ref[k]));
      e = _mm_add_ps(e, _mm_mul_ps(d, d));
    }
    _mm_storeu_ps(err + i, e);
  }
#endif
  for (; i < n; ++i) {
    float e = 0.f;
    for (int k = 0; k < 5; ++k) e += (s[i + k] - ref[k]) * (s[i + k] - ref[k]);
    err[i] = e;
  }
}

}  // namespace

EpipolarStereo::EpipolarStereo(const common::PinholeCamera& camera,
                               const common::ImageLevel& keyframe,
                               const common::ImageLevel& frame,
                               const common::Rigid3d& frame_from_kf, float affine_a,
                               float affine_b, const StereoOptions& options,
                               const common::Vignette* vignette)
    : camera_(camera), kf_(keyframe), frame_(frame), a_(affine_a), b_(affine_b),
      vignette_(vignette && !vignette->identity() ? vignette : nullptr), options_(options) {
  R_ = frame_from_kf.rotation.toRotationMatrix().cast<float>();
  t_ = frame_from_kf.translation.cast<float>();
  centre_in_kf_ = -(R_.transpose() * t_);
  fx_ = static_cast<float>(camera.fx);
  fy_ = static_cast<float>(camera.fy);
  cx_ = static_cast<float>(camera.cx);
  cy_ = static_cast<float>(camera.cy);
  baseline_ = t_.norm();
}

float EpipolarStereo::InvDepthAt(const Eigen::Vector3f& A, float u, float v, bool use_x) const {
  // Frame pixel of inverse depth d: proj(A + d t) with A = R * ray. Solve for d.
  if (use_x) {
    const float un = (u - cx_) / fx_;
    return (A.x() - un * A.z()) / (un * t_.z() - t_.x());
  }
  const float vn = (v - cy_) / fy_;
  return (A.y() - vn * A.z()) / (vn * t_.z() - t_.y());
}

StereoResult EpipolarStereo::Search(int x, int y, float d_min, float d_max) const {
  StereoResult res;
  const int w = kf_.width;
  if (x < 3 || y < 3 || x >= w - 3 || y >= kf_.height - 3) return res;
  const common::Texel& tp = kf_.texels[static_cast<size_t>(y) * w + x];
  const float g2 = tp.gx * tp.gx + tp.gy * tp.gy;
  if (g2 < options_.min_gradient * options_.min_gradient) return res;
  // Epipolar direction in the keyframe, towards the frame's centre (valid when the epipole
  // is at infinity too).
  const Eigen::Vector3f& C = centre_in_kf_;
  float lx = fx_ * C.x() - (x - cx_) * C.z();
  float ly = fy_ * C.y() - (y - cy_) * C.z();
  const float l_len2 = lx * lx + ly * ly;
  if (l_len2 < 1e-12f) return res;
  // Too close to the epipole (in pixels): depth is not observable.
  const float l_len = std::sqrt(l_len2);
  if (C.z() != 0.f) {
    const float ex = fx_ * C.x() / C.z() + cx_ - x, ey = fy_ * C.y() / C.z() + cy_ - y;
    if (ex * ex + ey * ey < options_.min_epipole_distance_px * options_.min_epipole_distance_px)
      return res;
  }
  lx /= l_len;
  ly /= l_len;
  const float epl_grad = tp.gx * lx + tp.gy * ly;
  if (epl_grad * epl_grad < options_.min_epl_gradient * options_.min_epl_gradient) return res;
  if (epl_grad * epl_grad < options_.min_epl_angle_cos * options_.min_epl_angle_cos * g2)
    return res;

  // Epipolar segment in the frame, far end (d_min) to near end (d_max).
  const Eigen::Vector3f ray((x - cx_) / fx_, (y - cy_) / fy_, 1.f);
  const Eigen::Vector3f A = R_ * ray;
  const Eigen::Vector3f p_far = A + d_min * t_;
  Eigen::Vector3f p_near = A + d_max * t_;
  if (p_far.z() <= 1e-4f) return res;
  if (p_near.z() <= 1e-4f) {
    // The near end is behind the frame camera: stop where the ray crosses z = small.
    const float d_cross = (1e-3f - A.z()) / t_.z();
    p_near = A + std::max(d_min, std::min(d_max, d_cross * 0.99f)) * t_;
    if (p_near.z() <= 1e-4f) return res;
  }
  float u0 = fx_ * p_far.x() / p_far.z() + cx_, v0 = fy_ * p_far.y() / p_far.z() + cy_;
  float u1 = fx_ * p_near.x() / p_near.z() + cx_, v1 = fy_ * p_near.y() / p_near.z() + cy_;
  float du = u1 - u0, dv = v1 - v0;
  float len = std::sqrt(du * du + dv * dv);
  if (!std::isfinite(len)) return res;
  float incx, incy;
  if (len < 1e-3f) {
    // Degenerate segment: use the direction of the line towards the near end.
    const Eigen::Vector3f p2 = A + (d_max + 1.f) * t_;
    incx = fx_ * p2.x() / p2.z() + cx_ - u0;
    incy = fy_ * p2.y() / p2.z() + cy_ - v0;
    const float n = std::sqrt(incx * incx + incy * incy);
    if (!(n > 1e-6f)) return res;
    incx /= n;
    incy /= n;
  } else {
    incx = du / len;
    incy = dv / len;
  }
  if (len > options_.max_search_px) {
    len = options_.max_search_px;
  }
  if (len < options_.min_search_px) {
    const float pad = 0.5f * (options_.min_search_px - len);
    u0 -= pad * incx;
    v0 -= pad * incy;
    len = options_.min_search_px;
  }
  // Five keyframe samples along the epipolar line, oriented like the frame's segment (the
  // same image direction: a surface patch moves between the views, it is not mirrored).
  if (lx * incx + ly * incy < 0.f) {
    lx = -lx;
    ly = -ly;
  }
  float ref[5];
  for (int k = 0; k < 5; ++k) {
    const float sx = x + (k - 2) * lx, sy = y + (k - 2) * ly;
    ref[k] = common::InterpolateBilinear(kf_.intensity.data(), w, sx, sy);
  }
  float grad_along = 0.f;
  for (int k = 0; k < 4; ++k) grad_along += (ref[k + 1] - ref[k]) * (ref[k + 1] - ref[k]);
  grad_along /= 4.f;
  // Include two samples before the start and after the end (the 5-sample window).
  const float start_u = u0 - 2.f * incx, start_v = v0 - 2.f * incy;
  const int steps = static_cast<int>(len) + 1;
  const float end_u = start_u + (steps + 3) * incx, end_v = start_v + (steps + 3) * incy;
  const int fw = frame_.width, fh = frame_.height;
  if (!common::InsideForInterpolation(start_u, start_v, fw, fh, 1.f) ||
      !common::InsideForInterpolation(end_u, end_v, fw, fh, 1.f)) {
    res.status = StereoStatus::kOutOfImage;
    return res;
  }
  // The frame's samples along the segment first, then the window's error at every step
  // (each summed in the same order as a sliding window would), then the best step.
  const int num_samples = steps + 4;
  thread_local std::vector<float> buffer;
  if (buffer.size() < static_cast<size_t>(2 * num_samples)) buffer.resize(2 * num_samples);
  float* samples = buffer.data();
  float* errors = samples + num_samples;
  // Raw intensities on both sides: the brightness relation of the vignette-divided ones
  // (a_, b_) becomes this pixel's, with the fall-off at the keyframe pixel and at the
  // segment's middle (it changes little over a segment).
  float a = a_, b = b_;
  if (vignette_) {
    const float wk = vignette_->InverseAtPixel(static_cast<float>(x), static_cast<float>(y));
    const float wf = vignette_->InverseAtPixel(start_u + 0.5f * (num_samples - 1) * incx,
                                               start_v + 0.5f * (num_samples - 1) * incy);
    a = a_ * wf / wk;
    b = b_ / wk;
  }
  SampleLine(frame_.intensity.data(), fw, start_u, start_v, incx, incy, num_samples, a, b,
             samples);
  WindowErrors(samples, ref, steps, errors);
  float best = 1e30f, second = 1e30f;
  int best_i = -1, second_i = -1;
  float best_prev = 1e30f, best_next = 1e30f;
  float prev_err = 1e30f;
  bool best_just_found = false;
  for (int i = 0; i < steps; ++i) {
    const float err = errors[i];
    if (best_just_found) {
      best_next = err;
      best_just_found = false;
    }
    if (err < best) {
      if (best_i >= 0 && i - best_i > 2) {
        second = best;
        second_i = best_i;
      }
      best = err;
      best_i = i;
      best_prev = prev_err;
      best_next = 1e30f;
      best_just_found = true;
    } else if (i - best_i > 2 && err < second) {
      second = err;
      second_i = i;
    }
    prev_err = err;
  }
  (void)second_i;
  if (best > options_.max_ssd) {
    res.status = StereoStatus::kBadMatch;
    return res;
  }
  if (second < 1e29f && best * options_.ambiguity_ratio > second) {
    res.status = StereoStatus::kAmbiguous;
    return res;
  }
  // Sub-pixel: parabola through the best error and its neighbours.
  float offset = 0.f;
  if (best_prev < 1e29f && best_next < 1e29f) {
    const float denom = best_prev - 2.f * best + best_next;
    if (denom > 1e-6f) offset = std::clamp(0.5f * (best_prev - best_next) / denom, -0.5f, 0.5f);
  }
  // Window centre of step i is sample i + 2 from the start, i.e. u0 + i * inc.
  const float mu = u0 + (best_i + offset) * incx, mv = v0 + (best_i + offset) * incy;
  const bool use_x = std::abs(incx) > std::abs(incy);
  const float d = InvDepthAt(A, mu, mv, use_x);
  const float d_next = InvDepthAt(A, mu + incx, mv + incy, use_x);
  if (!std::isfinite(d) || !std::isfinite(d_next) || d <= 0.f) {
    res.status = StereoStatus::kBadMatch;
    return res;
  }
  const float alpha = std::abs(d_next - d);  // inverse depth per pixel along the line
  const float geo = options_.sigma_epl_px * options_.sigma_epl_px * g2 / (epl_grad * epl_grad);
  const float photo =
      2.f * options_.sigma_intensity * options_.sigma_intensity / std::max(grad_along, 1.f);
  res.status = StereoStatus::kOk;
  res.inv_depth = d;
  res.variance = alpha * alpha * (geo + photo + 0.05f);
  return res;
}

}  // namespace dslam::enode
