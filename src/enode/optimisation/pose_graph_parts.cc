#include "enode/optimisation/pose_graph_parts.h"

#include <functional>

namespace dslam::enode {

using common::KeyframeId;
using common::Sim3d;

int PoseGraphParts::NewPart(KeyframeId anchor) {
  const int p = next_part_++;
  parts_[p] = Part{anchor, {anchor}};
  part_of_[anchor] = p;
  return p;
}

void PoseGraphParts::Seed(const common::PoseGraph& graph) {
  std::map<KeyframeId, KeyframeId> parent;
  std::function<KeyframeId(KeyframeId)> find = [&](KeyframeId v) {
    while (parent.at(v) != v) v = parent[v] = parent.at(parent.at(v));
    return v;
  };
  for (const auto& v : graph.vertices) parent[v.id] = v.id;
  for (const auto& e : graph.edges) {
    if (!parent.count(e.from) || !parent.count(e.to)) continue;
    const KeyframeId a = find(e.from), b = find(e.to);
    if (a != b) parent[b] = a;
  }
  std::map<KeyframeId, int> part_of_root;
  for (const auto& v : graph.vertices) {
    if (part_of_.count(v.id)) continue;
    const KeyframeId root = find(v.id);
    auto it = part_of_root.find(root);
    if (it == part_of_root.end()) {
      part_of_root[root] = NewPart(v.id);
    } else {
      parts_[it->second].members.push_back(v.id);
      part_of_[v.id] = it->second;
    }
  }
}

Sim3d PoseGraphParts::AddVertex(KeyframeId id, const Sim3d& pose,
                                const std::optional<KeyframeId>& predecessor) {
  const auto pred = predecessor ? part_of_.find(*predecessor) : part_of_.end();
  if (pred == part_of_.end()) {
    NewPart(id);
    return pose;
  }
  parts_[pred->second].members.push_back(id);
  part_of_[id] = pred->second;
  const auto c = correction_.find(*predecessor);
  if (c == correction_.end()) return pose;
  correction_[id] = c->second;
  return c->second * pose;
}

std::optional<uint32_t> PoseGraphParts::Join(const common::PoseGraphEdge& edge, common::PoseGraph* graph) {
  const auto pf = part_of_.find(edge.from), pt = part_of_.find(edge.to);
  if (pf == part_of_.end() || pt == part_of_.end() || pf->second == pt->second) return std::nullopt;
  std::map<KeyframeId, Sim3d*> pose;
  for (auto& v : graph->vertices) pose[v.id] = &v.map_from_kf;
  if (!pose.count(edge.from) || !pose.count(edge.to)) return std::nullopt;
  const int keep = std::min(pf->second, pt->second), move = std::max(pf->second, pt->second);
  // from_from_to = from^-1 * to: the moving end's pose as the edge puts it, over its pose now.
  const Sim3d c = move == pf->second
                      ? (*pose[edge.to] * edge.from_from_to.Inverse()) * pose[edge.from]->Inverse()
                      : (*pose[edge.from] * edge.from_from_to) * pose[edge.to]->Inverse();
  Part& moving = parts_[move];
  const uint32_t moved_map = moving.anchor.node;
  for (const KeyframeId& m : moving.members) {
    if (auto it = pose.find(m); it != pose.end()) *it->second = c * *it->second;
    auto corr = correction_.find(m);
    correction_[m] = corr == correction_.end() ? c : c * corr->second;
    part_of_[m] = keep;
    parts_[keep].members.push_back(m);
  }
  parts_.erase(move);
  return moved_map;
}

std::vector<KeyframeId> PoseGraphParts::Anchors() const {
  std::vector<KeyframeId> out;
  for (const auto& [i, p] : parts_) out.push_back(p.anchor);
  return out;
}

std::map<KeyframeId, uint32_t> PoseGraphParts::Detached() const {
  std::map<KeyframeId, uint32_t> out;
  for (auto it = parts_.begin(); it != parts_.end(); ++it) {
    if (it == parts_.begin()) continue;
    for (const KeyframeId& m : it->second.members) out[m] = it->second.anchor.node;
  }
  return out;
}

std::optional<uint32_t> PoseGraphParts::PartMap(KeyframeId id) const {
  const auto it = part_of_.find(id);
  if (it == part_of_.end()) return std::nullopt;
  return parts_.at(it->second).anchor.node;
}

}  // namespace dslam::enode
