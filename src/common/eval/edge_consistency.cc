#include "common/eval/edge_consistency.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <set>
#include <utility>

#include "common/core/percentile.h"

namespace dslam::common {
namespace {

// The ground-truth pose nearest to `t` (gt sorted by time), if within max_dt_s.
const Rigid3d* Nearest(const Trajectory& gt, double t, double max_dt_s) {
  auto it = std::lower_bound(gt.begin(), gt.end(), t,
                             [](const StampedPose& p, double x) { return p.timestamp_s < x; });
  const StampedPose* best = nullptr;
  if (it != gt.end()) best = &*it;
  if (it != gt.begin() && (!best || t - std::prev(it)->timestamp_s < best->timestamp_s - t))
    best = &*std::prev(it);
  if (!best || std::abs(best->timestamp_s - t) > max_dt_s) return nullptr;
  return &best->world_from_cam;
}

}  // namespace

Result<std::vector<EdgeRotationError>> EdgeRotationErrors(
    const PoseGraph& graph, const std::map<KeyframeId, double>& keyframe_times,
    const Trajectory& gt, double max_dt_s) {
  Trajectory sorted = gt;
  std::sort(sorted.begin(), sorted.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.timestamp_s < b.timestamp_s;
  });
  auto truth = [&](KeyframeId id) -> const Rigid3d* {
    auto it = keyframe_times.find(id);
    return it == keyframe_times.end() ? nullptr : Nearest(sorted, it->second, max_dt_s);
  };
  std::vector<EdgeRotationError> out;
  std::set<std::pair<KeyframeId, KeyframeId>> odometry_seen;
  for (const PoseGraphEdge& e : graph.edges) {
    EdgeRotationError r;
    r.from = e.from;
    r.to = e.to;
    const bool consecutive = e.from.node == e.to.node && e.to.local == e.from.local + 1;
    r.kind = consecutive && odometry_seen.insert({e.from, e.to}).second ? EdgeKind::kOdometry
                                                                        : EdgeKind::kOther;
    const Rigid3d* a = truth(e.from);
    const Rigid3d* b = truth(e.to);
    if (!a || !b) continue;
    // Sim3d::Log orders (v, w, sigma): the rotation block of the covariance is (3..5).
    const Eigen::LDLT<Matrix7d> info(e.information);
    if (info.info() != Eigen::Success || !(info.vectorD().minCoeff() > 0.0)) continue;
    const Matrix7d covariance = info.solve(Matrix7d::Identity());
    const Eigen::Matrix3d rotation_cov = covariance.block<3, 3>(3, 3);
    const Eigen::Quaterniond true_rel = a->rotation.conjugate() * b->rotation;
    const Eigen::AngleAxisd err(e.from_from_to.rotation.conjugate() * true_rel);
    double angle = err.angle();
    if (angle > M_PI) angle -= 2.0 * M_PI;
    const Eigen::Vector3d w = angle * err.axis();
    r.error_deg = std::abs(angle) * 180.0 / M_PI;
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
