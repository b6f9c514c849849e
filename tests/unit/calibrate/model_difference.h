// How far a fitted camera model is from the true one, over the whole image: for a grid of
// pixels inside the image less a 2% border, the true camera's ray through the pixel is put
// through the estimate, and the distance to the pixel measured. A principal point off by d px
// is nearly the same pictures as a camera turned by d / f (the board poses absorb it), so
// the difference is also measured after the turn of the camera frame that best maps one
// model onto the other.
#pragma once

#include <algorithm>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "common/camera/pinhole_camera.h"
#include "render/board.h"

namespace dslam::testing {

// Pixels every step_px over the image less a 2% border, with the true camera's rays.
inline std::vector<std::pair<Eigen::Vector2d, Eigen::Vector3d>> GridRays(
    const common::PinholeCamera& truth, int step_px) {
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector3d>> out;
  const double bx = 0.02 * truth.width, by = 0.02 * truth.height;
  for (double v = by; v <= truth.height - 1 - by; v += step_px)
    for (double u = bx; u <= truth.width - 1 - bx; u += step_px) {
      const Eigen::Vector2d n = tools::PixelToNormalised(truth, {u, v});
      out.emplace_back(Eigen::Vector2d(u, v), Eigen::Vector3d(n.x(), n.y(), 1.0));
    }
  return out;
}

// Largest distance between a pixel and where `estimate` projects the true ray through it,
// the rays first turned by estimate_from_true (identity: the raw difference).
inline double MaxPixelDifference(const common::PinholeCamera& truth,
                                 const common::PinholeCamera& estimate,
                                 const Eigen::Matrix3d& estimate_from_true) {
  double worst = 0;
  for (const auto& [px, ray] : GridRays(truth, 2))
    worst = std::max(worst, (estimate.ProjectDistorted(estimate_from_true * ray) - px).norm());
  return worst;
}

// The turn of the camera frame that best maps the true rays onto the estimate's pixels
// (Gauss-Newton on the pixel differences, numeric Jacobian).
inline Eigen::Matrix3d BestRotation(const common::PinholeCamera& truth,
                                    const common::PinholeCamera& estimate) {
  const auto grid = GridRays(truth, 8);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const auto& [px, ray] : grid) {
      const Eigen::Vector2d residual = estimate.ProjectDistorted(r * ray) - px;
      Eigen::Matrix<double, 2, 3> j;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Matrix3d turned =
            Eigen::AngleAxisd(1e-7, Eigen::Vector3d::Unit(k)).toRotationMatrix() * r;
        j.col(k) = (estimate.ProjectDistorted(turned * ray) - px - residual) / 1e-7;
      }
      jtj += j.transpose() * j;
      jtr += j.transpose() * residual;
    }
    const Eigen::Vector3d step = -jtj.ldlt().solve(jtr);
    if (step.norm() < 1e-15) break;
    r = Eigen::AngleAxisd(step.norm(), step.normalized()).toRotationMatrix() * r;
  }
  return r;
}

}  // namespace dslam::testing
