// Every keyframe received from each enode plus its latest pose graph. Written by the input
// module's thread only; read from any thread (snapshots are shared_ptr<const>).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "common/map/map_types.h"

namespace dslam::mnode {

class KeyframeStore {
 public:
  // Returns the number of keyframes stored for the keyframe's node.
  size_t Add(const common::KeyframePtr& keyframe);
  bool Contains(common::KeyframeId id) const;
  // Keeps the graph if its revision is newer than the stored one; returns whether it did.
  bool SetPoseGraph(uint32_t node, const std::shared_ptr<const common::PoseGraph>& graph);

  size_t KeyframeCount(uint32_t node) const;
  std::vector<common::KeyframePtr> Keyframes(uint32_t node) const;
  std::shared_ptr<const common::PoseGraph> PoseGraph(uint32_t node) const;
  std::vector<uint32_t> Nodes() const;

 private:
  struct NodeMap {
    std::vector<common::KeyframePtr> keyframes;  // in arrival order
    std::set<common::KeyframeId> ids;            // of each (the node's first map and sub-maps)
    std::shared_ptr<const common::PoseGraph> pose_graph;
  };
  mutable std::mutex mutex_;
  std::map<uint32_t, NodeMap> nodes_;  // guarded by mutex_
};

}  // namespace dslam::mnode
