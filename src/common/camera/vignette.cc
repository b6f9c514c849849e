#include "common/camera/vignette.h"

#include <algorithm>
#include <cmath>

namespace dslam::common {
namespace {

// Squared distance from the principal point to the farthest image corner (at least 1).
double FarthestCornerSquared(const PinholeCamera& camera) {
  const double far_u = std::max(camera.cx, camera.width - 1 - camera.cx);
  const double far_v = std::max(camera.cy, camera.height - 1 - camera.cy);
  return std::max(far_u * far_u + far_v * far_v, 1.0);
}

}  // namespace

double Vignette::NormalisedRho2(const PinholeCamera& camera, double u, double v) {
  return ((u - camera.cx) * (u - camera.cx) + (v - camera.cy) * (v - camera.cy)) /
         FarthestCornerSquared(camera);
}

Vignette::Vignette(const PinholeCamera& camera, double v1, double v2)
    : identity_(v1 == 0.0 && v2 == 0.0), v1_(v1), v2_(v2) {
  inv_r2_max_ = static_cast<float>(1.0 / FarthestCornerSquared(camera));
  cx_ = static_cast<float>(camera.cx);
  cy_ = static_cast<float>(camera.cy);
  for (int i = 0; i < kTable; ++i) {
    const double rho2 = static_cast<double>(i) * kMaxRho2 / (kTable - 1);
    inverse_[i] = static_cast<float>(std::exp(-(v1 * rho2 + v2 * rho2 * rho2)));
  }
}

}  // namespace dslam::common
