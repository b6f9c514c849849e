// Whether a pose graph's edge information matches the edges' real errors. Each edge with
// ground truth at both of its keyframes gets the rotation error of its measurement and the
// normalised squared error (NEES) of that error under the rotation block of the edge's
// covariance (the inverse of its information). For a kind of edge whose information is
// right the NEES is chi-square with 3 degrees of freedom: mean 3, median 2.37; larger
// means the information claims more than the measurements hold. Rotations only: they are
// free of the map's scale, which differs per keyframe in a Sim(3) graph.
#pragma once

#include <map>
#include <vector>

#include "common/core/status.h"
#include "common/io/trajectory_io.h"
#include "common/map/map_types.h"

namespace dslam::common {

// Odometry: the first edge of the graph between two consecutive keyframes of one node (the
// edge mapping makes as it hands the keyframe on); other: every other edge (constraint
// search, loop closures, inter-map edges).
enum class EdgeKind { kOdometry, kOther };

struct EdgeRotationError {
  KeyframeId from, to;
  EdgeKind kind = EdgeKind::kOdometry;
  double error_deg = 0.0;  // angle of measured^-1 * true relative rotation
  double sigma_deg = 0.0;  // RMS of the rotation block's standard deviations
  double nees = 0.0;
};

struct EdgeKindConsistency {
  int edges = 0;
  double mean_nees = 0.0, median_nees = 0.0;
  double mean_error_deg = 0.0, mean_sigma_deg = 0.0;
};

// `keyframe_times`: each keyframe's timestamp; `gt`: world_from_cam, associated to the
// nearest time within max_dt_s (`Associate`, as the trajectory scores). Edges without ground truth at both ends, or with an
// information that is not positive definite, are left out. An error when none is left.
Result<std::vector<EdgeRotationError>> EdgeRotationErrors(
    const PoseGraph& graph, const std::map<KeyframeId, double>& keyframe_times,
    const Trajectory& gt, double max_dt_s);

EdgeKindConsistency Summarise(const std::vector<EdgeRotationError>& errors, EdgeKind kind);

}  // namespace dslam::common
