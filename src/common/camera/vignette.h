// A camera's vignetting: the radial fall-off of brightness towards the image corners.
// observed = V(rho) * radiance with V = exp(v1 rho^2 + v2 rho^4), rho the distance to the
// principal point over the distance of the farthest image corner. Comparisons of one
// point's intensity at two image positions divide each by V there (the enode's tracking,
// depth filter and local window; enode/tracking/vignette_estimator.h learns V).
#pragma once

#include <algorithm>
#include <array>

#include "common/camera/pinhole_camera.h"

namespace dslam::common {

class Vignette {
 public:
  Vignette() = default;  // V = 1
  Vignette(const PinholeCamera& camera, double v1, double v2);
  // 1 / V at a level-0 pixel.
  float InverseAtPixel(float u, float v) const { return identity_ ? 1.f : InverseAt(Rho2(u, v, cx_, cy_, 0)); }

  bool identity() const { return identity_; }
  double v1() const { return v1_; }
  double v2() const { return v2_; }
  // 1 / V at squared normalised radius rho2 (clamped to the table's range).
  float InverseAt(float rho2) const {
    if (identity_) return 1.f;
    const float s = std::min(std::max(rho2, 0.f), kMaxRho2) * (kTable - 1) / kMaxRho2;
    const int i = std::min(static_cast<int>(s), kTable - 2);
    const float f = s - i;
    return inverse_[i] + f * (inverse_[i + 1] - inverse_[i]);
  }
  // rho^2 of level-l pixel (u, v): level-0 offsets are 2^l times the level's.
  float Rho2(float u, float v, float cx_l, float cy_l, int level) const {
    const float du = u - cx_l, dv = v - cy_l;
    return (du * du + dv * dv) * inv_r2_max_ * static_cast<float>(1 << (2 * level));
  }
  // Squared normalised radius of a level-0 pixel.
  static double NormalisedRho2(const PinholeCamera& camera, double u, double v);

 private:
  static constexpr int kTable = 1024;
  static constexpr float kMaxRho2 = 1.5f;
  bool identity_ = true;
  double v1_ = 0, v2_ = 0;
  float inv_r2_max_ = 0.f;
  float cx_ = 0.f, cy_ = 0.f;
  std::array<float, kTable> inverse_{};
};

}  // namespace dslam::common
