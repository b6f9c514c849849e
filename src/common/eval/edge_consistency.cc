#include "common/eval/edge_consistency.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <set>
#include <utility>

#include "common/core/percentile.h"
#include "common/eval/trajectory_eval.h"

namespace dslam::common {

Result<std::vector<EdgeRotationError>> EdgeRotationErrors(
    const PoseGraph& graph, const std::map<KeyframeId, double>& keyframe_times,
    const Trajectory& gt, double max_dt_s) {
  // Each keyframe's ground truth, associated by time as the trajectory scores are.
  Trajectory stamps;
  std::map<double, KeyframeId> by_time;
  for (const auto& [id, t] : keyframe_times) {
    stamps.push_back({t, Rigid3d()});
    by_time[t] = id;
  }
  std::map<KeyframeId, Rigid3d> truth;
  for (const PosePair& p : Associate(gt, stamps, max_dt_s)) truth[by_time.at(p.timestamp_s)] = p.gt;
  std::vector<EdgeRotationError> out;
  std::set<std::pair<KeyframeId, KeyframeId>> odometry_seen;
  for (const PoseGraphEdge& e : graph.edges) {
    EdgeRotationError r;
    r.from = e.from;
    r.to = e.to;
    const bool consecutive = e.from.node == e.to.node && e.to.local == e.from.local + 1;
    r.kind = consecutive && odometry_seen.insert({e.from, e.to}).second ? EdgeKind::kOdometry
                                                                        : EdgeKind::kOther;
    const auto a = truth.find(e.from), b = truth.find(e.to);
    if (a == truth.end() || b == truth.end()) continue;
    // Sim3d::Log orders (v, w, sigma): the rotation block of the covariance is (3..5).
    const Eigen::LDLT<Matrix7d> info(e.information);
    if (info.info() != Eigen::Success || !(info.vectorD().minCoeff() > 0.0)) continue;
    const Matrix7d covariance = info.solve(Matrix7d::Identity());
    const Eigen::Matrix3d rotation_cov = covariance.block<3, 3>(3, 3);
    const Eigen::Quaterniond true_rel = a->second.rotation.conjugate() * b->second.rotation;
    const Eigen::Vector3d w =
        Rigid3d(e.from_from_to.rotation.conjugate() * true_rel, Eigen::Vector3d::Zero())
            .Log()
            .tail<3>();
    r.error_deg = w.norm() * 180.0 / M_PI;
    r.sigma_deg = std::sqrt(rotation_cov.trace() / 3.0) * 180.0 / M_PI;
    r.nees = w.dot(rotation_cov.ldlt().solve(w));
    if (!std::isfinite(r.nees)) continue;
    out.push_back(r);
  }
  if (out.empty()) return Status::Error("no pose-graph edge has ground truth at both keyframes");
  return out;
}

EdgeKindConsistency Summarise(const std::vector<EdgeRotationError>& errors, EdgeKind kind) {
  EdgeKindConsistency s;
  std::vector<double> nees;
  for (const EdgeRotationError& e : errors) {
    if (e.kind != kind) continue;
    ++s.edges;
    nees.push_back(e.nees);
    s.mean_nees += e.nees;
    s.mean_error_deg += e.error_deg;
    s.mean_sigma_deg += e.sigma_deg;
  }
  if (s.edges == 0) return s;
  s.mean_nees /= s.edges;
  s.mean_error_deg /= s.edges;
  s.mean_sigma_deg /= s.edges;
  s.median_nees = Percentile(nees, 0.5);
  return s;
}

}  // namespace dslam::common
