#include "common/eval/merge_eval.h"

#include <cmath>

#include "common/geometry/umeyama.h"

namespace dslam::common {
namespace {

// G_i: Umeyama Sim(3) over each keyframe's camera centre and two points a tenth of the
// trajectory's extent (RMS distance from its centroid, in each trajectory's own units) ahead
// of and below the camera. Centres alone leave the rotation about a straight path
// undetermined (a car on a straight road: KITTI 07 frames 40-99 spread 150x less across
// the road than along it, and their position-only alignment rolled 25 deg on noise); the
// cameras' orientations fix it. With exact data every variant gives the same G.
Result<Sim3d> AlignTrajectory(const std::vector<PosePair>& pairs) {
  if (pairs.size() < 3) return Status::Error("need at least 3 associated poses, have " + std::to_string(pairs.size()));
  Eigen::Vector3d gt_mean = Eigen::Vector3d::Zero(), est_mean = Eigen::Vector3d::Zero();
  for (const PosePair& p : pairs) {
    gt_mean += p.gt.translation;
    est_mean += p.est.translation;
  }
  gt_mean /= static_cast<double>(pairs.size());
  est_mean /= static_cast<double>(pairs.size());
  double gt_extent = 0, est_extent = 0;
  for (const PosePair& p : pairs) {
    gt_extent += (p.gt.translation - gt_mean).squaredNorm();
    est_extent += (p.est.translation - est_mean).squaredNorm();
  }
  gt_extent = std::sqrt(gt_extent / static_cast<double>(pairs.size()));
  est_extent = std::sqrt(est_extent / static_cast<double>(pairs.size()));
  if (!(gt_extent > 0) || !(est_extent > 0)) return Status::Error("the keyframes do not move: no alignment");
  std::vector<Eigen::Vector3d> src, dst;
  for (const PosePair& p : pairs) {
    src.push_back(p.est.translation);
    dst.push_back(p.gt.translation);
    for (int axis = 1; axis <= 2; ++axis) {  // the camera's y (down) and z (ahead) axes
      src.push_back(p.est.translation + 0.1 * est_extent * p.est.rotation.toRotationMatrix().col(axis));
      dst.push_back(p.gt.translation + 0.1 * gt_extent * p.gt.rotation.toRotationMatrix().col(axis));
    }
  }
  return AlignUmeyama(src, dst, /*estimate_scale=*/true);
}

}  // namespace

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
  auto g_i = AlignTrajectory(Associate(gt_i, est_i, max_dt_s));
  if (!g_i.ok()) return g_i.status().WithContext("node i");
  auto g_j = AlignTrajectory(Associate(gt_j, est_j, max_dt_s));
  if (!g_j.ok()) return g_j.status().WithContext("node j");
  return ScoreMergeTransform(*g_i, *g_j, map_j_from_map_i, centroid);
}

}  // namespace dslam::common
