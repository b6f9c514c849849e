#include "replay/fleet_plan.h"

#include <cmath>
#include <map>
#include <random>

namespace dslam::tools {

common::Result<std::vector<AgentPlan>> PlanFleet(const FleetPlanOptions& o,
                                                 const std::vector<RecordedStream>& streams) {
  if (o.agents < 1) return common::Status::Error("--agents must be >= 1");
  if (streams.empty()) return common::Status::Error("no streams to replay");
  if (o.first_node < 1 || o.first_node + static_cast<uint32_t>(o.agents) - 1 > 65535)
    return common::Status::Error("node ids first_node..first_node+agents-1 must be 1..65535");
  if (!(o.min_scale > 0) || o.max_scale < o.min_scale)
    return common::Status::Error("scale range must satisfy 0 < min <= max");
  if (o.max_keyframes < 0) return common::Status::Error("--max-keyframes must be >= 0");
  for (const auto& s : streams)
    if (s.keyframes.empty())
      return common::Status::Error("stream of node " + std::to_string(s.node) + " is empty");
  const size_t k = streams.size();
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<AgentPlan> plans;
  for (int i = 0; i < o.agents; ++i) {
    AgentPlan a;
    a.node = o.first_node + static_cast<uint32_t>(i);
    a.stream = static_cast<size_t>(i) % k;
    const size_t copy = static_cast<size_t>(i) / k;
    const size_t copies = (static_cast<size_t>(o.agents) - a.stream + k - 1) / k;
    const size_t length = streams[a.stream].keyframes.size();
    a.start = copy * length / copies;
    a.keyframes = o.max_keyframes > 0 ? static_cast<size_t>(o.max_keyframes) : length;
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));  // uniform on S3
    const Eigen::Vector3d t(o.max_translation_m * (2 * unit(rng) - 1),
                            o.max_translation_m * (2 * unit(rng) - 1),
                            o.max_translation_m * (2 * unit(rng) - 1));
    const double s = std::exp(std::log(o.min_scale) +
                              unit(rng) * (std::log(o.max_scale) - std::log(o.min_scale)));
    a.map_from_recorded = common::Sim3d(q.normalized(), t, s);
    plans.push_back(a);
  }
  return plans;
}

const common::KeyframePtr& AgentKeyframe(const AgentPlan& agent,
                                         const std::vector<RecordedStream>& streams, size_t k) {
  const auto& keyframes = streams[agent.stream].keyframes;
  return keyframes[(agent.start + k) % keyframes.size()];
}

namespace {
uint32_t ReplayedMap(uint32_t recorded_map, uint32_t node) {
  return common::SubmapId(node, common::SubmapIndex(recorded_map));
}
// Keyframe coordinates of the replayed map are `s` times the recorded ones.
common::Sim3d ScaleUnits(double s) {
  return common::Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), s);
}
}  // namespace

common::Keyframe ReplayedKeyframe(const common::Keyframe& recorded,
                                  const common::Sim3d& recorded_pose, const AgentPlan& agent,
                                  uint32_t local) {
  const double s = agent.map_from_recorded.scale;
  common::Keyframe kf = recorded;
  kf.id = {ReplayedMap(recorded.id.node, agent.node), local};
  // map'_from_kf' = A * map_from_kf * kf_from_kf' with kf' = s * kf.
  kf.map_from_kf = agent.map_from_recorded * recorded_pose * ScaleUnits(1.0 / s);
  if (!recorded.inv_depth.empty()) {
    kf.inv_depth = recorded.inv_depth / s;  // zeros stay zero
    kf.variance = recorded.variance / (s * s);
  }
  for (auto& f : kf.features) f.point_in_kf *= static_cast<float>(s);
  return kf;
}

std::optional<common::KeyframeId> ReplayedId(const AgentPlan& agent,
                                             const std::vector<RecordedStream>& streams,
                                             common::KeyframeId recorded, size_t count) {
  const auto& keyframes = streams[agent.stream].keyframes;
  const size_t n = keyframes.size();
  // A stream sent more than once (max_keyframes > its length) re-uses ids: the latest wins.
  for (size_t k = std::min(count, agent.keyframes); k-- > 0;)
    if (keyframes[(agent.start + k) % n]->id == recorded)
      return common::KeyframeId{ReplayedMap(recorded.node, agent.node), static_cast<uint32_t>(k)};
  return std::nullopt;
}

common::PoseGraph ReplayedPoseGraph(const AgentPlan& agent,
                                    const std::vector<RecordedStream>& streams, size_t count,
                                    uint64_t revision) {
  const RecordedStream& stream = streams[agent.stream];
  const double s = agent.map_from_recorded.scale;
  common::PoseGraph graph;
  graph.node = agent.node;
  graph.revision = revision;
  std::map<common::KeyframeId, common::KeyframeId> ids;  // recorded -> replayed (latest copy)
  count = std::min(count, agent.keyframes);
  for (size_t k = 0; k < count; ++k) {
    const common::KeyframePtr& kf = AgentKeyframe(agent, streams, k);
    const common::KeyframeId id{ReplayedMap(kf->id.node, agent.node), static_cast<uint32_t>(k)};
    ids[kf->id] = id;
    const auto pose = stream.poses.find(kf->id);
    graph.vertices.push_back(
        {id, agent.map_from_recorded *
                 (pose == stream.poses.end() ? kf->map_from_kf : pose->second) *
                 ScaleUnits(1.0 / s)});
  }
  for (const auto& e : stream.edges) {
    const auto from = ids.find(e.from), to = ids.find(e.to);
    if (from == ids.end() || to == ids.end()) continue;
    common::PoseGraphEdge out = e;
    out.from = from->second;
    out.to = to->second;
    out.from_from_to = ScaleUnits(s) * e.from_from_to * ScaleUnits(1.0 / s);
    graph.edges.push_back(out);
  }
  return graph;
}

}  // namespace dslam::tools
