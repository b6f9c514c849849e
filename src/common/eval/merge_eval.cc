#include "common/eval/merge_eval.h"

#include <cmath>

namespace dslam::common {

MergeError ScoreMergeTransform(const Sim3d& world_from_map_i, const Sim3d& world_from_map_j,
                               const Sim3d& map_j_from_map_i, const Eigen::Vector3d& centroid) {
  const Sim3d e = world_from_map_j * map_j_from_map_i * world_from_map_i.Inverse();
  MergeError err;
  err.rotation_deg = RotationAngle(e.rotation) * 180.0 / M_PI;
  err.translation_m = (e * centroid - centroid).norm();
  err.scale = std::abs(e.scale - 1.0);
  return err;
}

Result<MergeError> ScoreMerge(const Trajectory& gt_i, const Trajectory& est_i,
                              const Trajectory& gt_j, const Trajectory& est_j,
                              const Sim3d& map_j_from_map_i, const Eigen::Vector3d& centroid,
                              double max_dt_s) {
  auto ate_i = ComputeAte(Associate(gt_i, est_i, max_dt_s), Alignment::kSim3);
  if (!ate_i.ok()) return ate_i.status().WithContext("node i");
  auto ate_j = ComputeAte(Associate(gt_j, est_j, max_dt_s), Alignment::kSim3);
  if (!ate_j.ok()) return ate_j.status().WithContext("node j");
  return ScoreMergeTransform(ate_i->gt_from_est, ate_j->gt_from_est, map_j_from_map_i, centroid);
}

}  // namespace dslam::common
