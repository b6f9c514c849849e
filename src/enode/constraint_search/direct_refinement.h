// Direct refinement of a keyframe-to-keyframe Sim(3) constraint (as LSD-SLAM checks its
// constraints photometrically): the rotation and translation found from matched features
// are refined by direct image alignment of one keyframe's image against the other's
// semi-dense depth; the scale is then measured by comparing the two depth maps. Feature positions carry
// about a pixel of noise, the alignment uses every semi-dense pixel, so the refined edge is
// as precise as the odometry edges it is optimised with.
#pragma once

#include <optional>

#include "common/geometry/sim3.h"
#include "common/map/map_types.h"
#include "enode/tracking/direct_tracker.h"

namespace dslam::enode {

struct DirectRefinementOptions {
  TrackerOptions tracker;
  // Accepted when the aligned image keeps this good fraction (points within the Huber
  // threshold) and the camera centre moves by at most max_correction (in `to`'s units,
  // whose mean inverse depth is 1) from the features' estimate.
  float min_good_fraction = 0.5f;
  double max_correction = 0.1;
  int max_points_per_level = 6000;
  // Scale from the two depth maps (pixels with variance < max_relative_variance * D^2);
  // used when at least min_scale_pixels agree and it is within max_log_scale_correction of
  // the features' scale, else the features' scale is kept (with no scale information).
  float max_relative_variance = 0.01f;
  int min_scale_pixels = 200;
  double max_log_scale_correction = 0.3;
  double scale_effective_pixels = 200.0;
};

struct DirectRefinement {
  common::Sim3d from_from_to;  // refined
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
  double scale_information = 0.0;  // of the log-scale; 0 = the features' scale was kept
  int scale_pixels = 0;
  float good_fraction = 0.f;
  double correction = 0.0;
};

// `from_from_to` maps `to`'s keyframe coordinates into `from`'s (x_from = s R x_to + t).
// nullopt when either keyframe lacks image/depth or the alignment does not hold up.
std::optional<DirectRefinement> RefineConstraintDirect(const common::Keyframe& from,
                                                       const common::Keyframe& to,
                                                       const common::Sim3d& from_from_to,
                                                       const DirectRefinementOptions& options);

}  // namespace dslam::enode
