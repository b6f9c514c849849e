#include "experiment/real_score.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "common/eval/merge_eval.h"

namespace dslam::tools {
namespace {

constexpr double kSameInstantS = 1e-6;

bool ByTime(const common::StampedPose& a, const common::StampedPose& b) {
  return a.timestamp_s < b.timestamp_s;
}

// |t - nearest ground-truth time|, or infinity for an empty trajectory.
double NearestDt(const common::Trajectory& gt, double t) {
  double best = INFINITY;
  for (const auto& p : gt) best = std::min(best, std::abs(p.timestamp_s - t));
  return best;
}

}  // namespace

double JointPathLength(const std::vector<AgentTrajectories>& agents) {
  std::map<std::string, common::Trajectory> by_source;
  for (const AgentTrajectories& a : agents) {
    common::Trajectory& t = by_source[a.source];
    t.insert(t.end(), a.gt.begin(), a.gt.end());
  }
  double length = 0;
  for (auto& [source, t] : by_source) {
    std::stable_sort(t.begin(), t.end(), ByTime);
    common::Trajectory unique;
    for (const auto& p : t)
      if (unique.empty() || p.timestamp_s - unique.back().timestamp_s > kSameInstantS) unique.push_back(p);
    length += PathLength(unique);
  }
  return length;
}

common::Trajectory PeerKeyframes(const common::Trajectory& merged, const common::Trajectory& own) {
  std::vector<bool> used(own.size(), false);
  common::Trajectory peers;
  for (const auto& m : merged) {
    bool is_own = false;
    for (size_t i = 0; i < own.size() && !is_own; ++i) {
      if (used[i] || std::abs(own[i].timestamp_s - m.timestamp_s) > kSameInstantS) continue;
      if ((own[i].world_from_cam.translation - m.world_from_cam.translation).norm() > 1e-6) continue;
      used[i] = is_own = true;
    }
    if (!is_own) peers.push_back(m);
  }
  return peers;
}

common::Result<MergedAte> ComputeMergedAte(const std::vector<AgentTrajectories>& agents, size_t node,
                                           double max_dt_s) {
  if (node >= agents.size()) return common::Status::Error("no agent " + std::to_string(node + 1));
  const AgentTrajectories& self = agents[node];
  std::vector<common::PosePair> pairs = common::Associate(self.gt, self.own, max_dt_s);
  const size_t own_count = pairs.size();
  // Each peer keyframe goes to the other agent with ground truth nearest its time.
  std::vector<common::Trajectory> by_agent(agents.size());
  for (const auto& p : PeerKeyframes(self.merged, self.own)) {
    size_t best = agents.size();
    double best_dt = max_dt_s;
    for (size_t k = 0; k < agents.size(); ++k) {
      if (k == node) continue;
      const double dt = NearestDt(agents[k].gt, p.timestamp_s);
      if (dt <= best_dt) {
        best = k;
        best_dt = dt;
      }
    }
    if (best < agents.size()) by_agent[best].push_back(p);
  }
  for (size_t k = 0; k < agents.size(); ++k) {
    if (by_agent[k].empty()) continue;
    const auto peer_pairs = common::Associate(agents[k].gt, by_agent[k], max_dt_s);
    pairs.insert(pairs.end(), peer_pairs.begin(), peer_pairs.end());
  }
  auto ate = common::ComputeAte(pairs, common::Alignment::kSim3);
  if (!ate.ok()) return ate.status().WithContext("node " + std::to_string(node + 1) + " merged keyframes");
  MergedAte out;
  out.own = static_cast<int>(own_count);
  out.peers = static_cast<int>(pairs.size() - own_count);
  out.own_pairs.assign(ate->pairs.begin(), ate->pairs.begin() + static_cast<std::ptrdiff_t>(own_count));
  out.peer_pairs.assign(ate->pairs.begin() + static_cast<std::ptrdiff_t>(own_count), ate->pairs.end());
  out.ate = std::move(*ate);
  return out;
}

common::Result<MergeScore> ScoreMergeEvent(const std::vector<AgentTrajectories>& agents,
                                           const MergeEvent& merge, double joint_path_m,
                                           double max_dt_s) {
  if (merge.node_a < 1 || merge.node_b < 1 || merge.node_a > agents.size() || merge.node_b > agents.size())
    return common::Status::Error("merge of nodes " + std::to_string(merge.node_a) + " and " +
                                 std::to_string(merge.node_b) + ": no such agents");
  const AgentTrajectories& a = agents[merge.node_a - 1];
  const AgentTrajectories& b = agents[merge.node_b - 1];
  std::vector<Eigen::Vector3d> c = PositionsAt(a.gt, merge.timestamps_a);
  const auto cb = PositionsAt(b.gt, merge.timestamps_b);
  c.insert(c.end(), cb.begin(), cb.end());
  if (c.empty()) {
    for (const auto& p : a.gt) c.push_back(p.world_from_cam.translation);
    for (const auto& p : b.gt) c.push_back(p.world_from_cam.translation);
  }
  if (c.empty()) return common::Status::Error("merge: no ground truth for either node");
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : c) centroid += p;
  centroid /= static_cast<double>(c.size());
  // i = node b, j = node a: the mnode's transform is map_a_from_map_b.
  auto err = common::ScoreMerge(b.gt, b.own, a.gt, a.own, merge.map_a_from_map_b, centroid, max_dt_s);
  if (!err.ok()) return err.status().WithContext("merge of nodes " + std::to_string(merge.node_a) + " and " +
                                                 std::to_string(merge.node_b));
  MergeScore s;
  s.node_a = merge.node_a;
  s.node_b = merge.node_b;
  s.time_s = merge.t_s;
  s.keyframe_pairs = merge.keyframe_pairs;
  s.inlier_points = merge.inlier_points;
  s.translation_m = err->translation_m;
  s.translation_pct = joint_path_m > 0 ? 100 * err->translation_m / joint_path_m : 0;
  s.rotation_deg = err->rotation_deg;
  s.scale_pct = 100 * err->scale;
  return s;
}

Spread SpreadOf(std::vector<double> v) {
  Spread s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  return s;
}

}  // namespace dslam::tools
