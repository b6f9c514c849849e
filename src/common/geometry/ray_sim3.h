// Refinement of the Sim(3) between two maps from points that each map reconstructed with a
// monocular keyframe.
//
// Such a point is known well across its keyframe's viewing ray (the pixel) and poorly along
// it (the depth). A 3D-3D fit (Umeyama) weighs every direction alike, so the depth errors of
// the points of a few keyframes tilt the fitted rotation. Here each point pair's 3D error
// (map b's point carried into keyframe a, minus keyframe a's point) is weighed by the
// covariance of both points, elongated along each keyframe's ray: depth standard deviation
// along it, a bearing standard deviation times the range across it. A depth error of one side
// then counts only as much as the other side's depth and bearing fail to explain it (as
// ORB-SLAM refines a loop's Sim(3) on reprojection errors, with the depths kept).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/geometry/sim3.h"

namespace dslam::common {

// One point as keyframe a of map a and keyframe b of map b reconstructed it.
struct RayPointPair {
  Sim3d map_a_from_kf_a;
  Sim3d map_b_from_kf_b;
  Eigen::Vector3d in_kf_a;  // camera coordinates of keyframe a
  Eigen::Vector3d in_kf_b;  // camera coordinates of keyframe b
  double sigma_a = 0, sigma_b = 0;  // depth standard deviations in the keyframes' units (0: unknown)
  // Bearing standard deviations in each keyframe's tangent plane, e.g. one pixel over its
  // focal length (0: RayRefineOptions::sigma_bearing).
  double bearing_a = 0, bearing_b = 0;
};

struct RayRefineOptions {
  int iterations = 10;  // Levenberg-Marquardt steps
  // Bearing standard deviation, tangent-plane units (unit focal length), for pairs that do
  // not give their own: about a pixel at a 640x480 camera's focal length.
  double sigma_bearing = 0.002;
  // Unknown depth deviations take the median relative deviation (sigma / range) of the known
  // ones on their side; none falls below this fraction of that median, so that a few
  // overconfident pixels do not carry the fit.
  double min_sigma_fraction = 0.25;
  // Huber threshold on a pair's whitened error: this factor times the median of the step.
  double huber_factor = 1.5;
};

// map_a_from_map_b refined from `initial` (robust: Huber weights whose threshold follows the
// median error; each step taken lowers the robust cost). Needs at least 4 pairs with both
// points in front of their keyframes and, on each side, at least one known depth deviation.
Result<Sim3d> RefineSim3OnRays(const std::vector<RayPointPair>& pairs, const Sim3d& initial,
                               const RayRefineOptions& options = {});

}  // namespace dslam::common
