#include "replay/fleet_score.h"

#include <map>

#include "common/core/union_find.h"
#include "common/eval/merge_eval.h"

namespace dslam::tools {
namespace {

Eigen::Vector3d TruthCentroid(const common::Trajectory& truth, const std::vector<double>& times,
                              int* count) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (double t : times) {
    const common::StampedPose* best = nullptr;
    for (const auto& p : truth)
      if (!best || std::abs(p.timestamp_s - t) < std::abs(best->timestamp_s - t)) best = &p;
    if (best && std::abs(best->timestamp_s - t) < 0.01) {
      sum += best->world_from_cam.translation;
      ++*count;
    }
  }
  return sum;
}

}  // namespace

common::Result<FleetScore> ScoreFleet(const std::vector<RecordedStream>& streams,
                                      const std::vector<AgentPlan>& agents,
                                      const std::vector<MergeEvent>& events,
                                      const FleetScoreOptions& options) {
  std::map<uint32_t, const AgentPlan*> by_node;
  for (const auto& a : agents) by_node[a.node] = &a;
  const auto place_of = [&](const AgentPlan& a) { return streams[a.stream].place; };
  FleetScore score;
  common::UnionFind<uint32_t> merged;  // over right merges
  for (const MergeEvent& e : events) {
    ScoredMerge m;
    m.t_s = e.t_s;
    m.a = e.node_a;
    m.b = e.node_b;
    const auto ia = by_node.find(e.node_a), ib = by_node.find(e.node_b);
    if (ia == by_node.end() || ib == by_node.end()) {
      m.wrong = true;
      m.why = "a node that is not a replayed agent";
      score.merges.push_back(m);
      ++score.wrong_merges;
      continue;
    }
    const AgentPlan& a = *ia->second;
    const AgentPlan& b = *ib->second;
    const RecordedStream& sa = streams[a.stream];
    const RecordedStream& sb = streams[b.stream];
    m.same_place = place_of(a) == place_of(b);
    if (!m.same_place) {
      m.wrong = true;
      m.why = "places " + place_of(a) + " and " + place_of(b) + " share nothing";
    } else if (!sa.truth.empty() && !sb.truth.empty()) {
      // The estimate between the recorded maps: map_sa <- map_a <- map_b <- map_sb.
      const common::Sim3d recorded_a_from_b =
          a.map_from_recorded.Inverse() * e.map_a_from_map_b * b.map_from_recorded;
      int n = 0;
      Eigen::Vector3d c =
          TruthCentroid(sa.truth, e.timestamps_a, &n) + TruthCentroid(sb.truth, e.timestamps_b, &n);
      if (n == 0) {
        for (const auto& p : sa.truth) c += p.world_from_cam.translation;
        n = static_cast<int>(sa.truth.size());
      }
      c /= static_cast<double>(n);
      // i = b, j = a: the merge estimates map_a_from_map_b.
      auto err = common::ScoreMerge(sb.truth, sb.OwnTrajectory(), sa.truth, sa.OwnTrajectory(),
                                    recorded_a_from_b, c);
      if (!err.ok())
        return err.status().WithContext("scoring merge " + std::to_string(m.a) + "-" +
                                        std::to_string(m.b));
      m.scored = true;
      m.rotation_deg = err->rotation_deg;
      m.translation_m = err->translation_m;
      m.scale_error = err->scale;
      if (m.rotation_deg > options.max_rotation_deg ||
          m.translation_m > options.max_translation_m) {
        m.wrong = true;
        m.why = "transform off by " + std::to_string(m.rotation_deg) + " deg, " +
                std::to_string(m.translation_m * 100) + " cm";
      }
    }
    if (m.wrong)
      ++score.wrong_merges;
    else
      merged.Join(m.a, m.b);
    score.merges.push_back(m);
  }
  for (size_t i = 0; i < agents.size(); ++i)
    for (size_t j = i + 1; j < agents.size(); ++j) {
      if (place_of(agents[i]) != place_of(agents[j])) continue;
      ++score.expected_pairs;
      if (merged.Same(agents[i].node, agents[j].node)) ++score.merged_pairs;
    }
  return score;
}

}  // namespace dslam::tools
