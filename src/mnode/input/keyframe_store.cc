#include "mnode/input/keyframe_store.h"

namespace dslam::mnode {

size_t KeyframeStore::Add(const common::KeyframePtr& keyframe) {
  std::lock_guard<std::mutex> lock(mutex_);
  // Per node: its sub-maps' keyframes (map ids with the node as owner) are the node's too.
  auto& node = nodes_[common::MapOwner(keyframe->id.node)];
  if (node.ids.insert(keyframe->id).second) node.keyframes.push_back(keyframe);
  return node.keyframes.size();
}

bool KeyframeStore::Contains(common::KeyframeId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = nodes_.find(common::MapOwner(id.node));
  return it != nodes_.end() && it->second.ids.count(id) > 0;
}

bool KeyframeStore::SetPoseGraph(uint32_t node,
                                 const std::shared_ptr<const common::PoseGraph>& graph) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& stored = nodes_[node].pose_graph;
  if (stored && stored->revision >= graph->revision) return false;
  stored = graph;
  return true;
}

size_t KeyframeStore::KeyframeCount(uint32_t node) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = nodes_.find(node);
  return it == nodes_.end() ? 0 : it->second.keyframes.size();
}

std::vector<common::KeyframePtr> KeyframeStore::Keyframes(uint32_t node) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = nodes_.find(node);
  return it == nodes_.end() ? std::vector<common::KeyframePtr>() : it->second.keyframes;
}

std::shared_ptr<const common::PoseGraph> KeyframeStore::PoseGraph(uint32_t node) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = nodes_.find(node);
  return it == nodes_.end() ? nullptr : it->second.pose_graph;
}

std::vector<uint32_t> KeyframeStore::Nodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<uint32_t> out;
  for (const auto& [node, map] : nodes_) out.push_back(node);
  return out;
}

}  // namespace dslam::mnode
