// Scoring a map merge (DESIGN.md, "How to score a merge"): G_i aligns node i's own keyframe
// trajectory to ground truth (Umeyama Sim(3), map_i -> world). The merge estimates T_ji
// (map_i -> map_j). E = G_j * T_ji * G_i^-1 is the identity for a perfect merge.
#pragma once

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/eval/trajectory_eval.h"
#include "common/geometry/sim3.h"

namespace dslam::common {

struct MergeError {
  double rotation_deg = 0;
  double translation_m = 0;  // |E(c) - c|, c = ground-truth centroid behind the merge
  double scale = 0;          // |s(E) - 1|
};

MergeError ScoreMergeTransform(const Sim3d& world_from_map_i, const Sim3d& world_from_map_j,
                               const Sim3d& map_j_from_map_i, const Eigen::Vector3d& centroid);

// Aligns each node's estimate to its ground truth and scores the merge. G_i is fitted to the
// keyframes' poses, not their centres only (merge_eval.cc: a straight path's centres leave
// its roll undetermined).
Result<MergeError> ScoreMerge(const Trajectory& gt_i, const Trajectory& est_i,
                              const Trajectory& gt_j, const Trajectory& est_j,
                              const Sim3d& map_j_from_map_i, const Eigen::Vector3d& centroid,
                              double max_dt_s = 0.01);

}  // namespace dslam::common
