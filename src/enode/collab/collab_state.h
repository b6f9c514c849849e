// What the collaboration (hub) thread does with collaboration (DESIGN.md, map merge); every
// method runs on that thread (CollabHub::Handle), which owns this state. Streams the own
// keyframes and pose graphs out (the optimisation thread hands them to the hub's queue),
// and on a merge command joins the
// peer's map: connects (the side that sends its map), exchanges maps, then keeps the peer's
// keyframes, pose graphs and virtual objects current and forwards them to its other peers
// (chains: A-B, B-C lets A see C).
// Peers get only what is in the frame of the node's first map: a sub-map not joined to it
// yet (common::SubmapId, enode/optimisation/pose_graph_parts.h) has a frame of its own, so
// its keyframes wait here, and its vertices stay out of the pose graphs and maps peers get,
// until a pose graph shows the join; then they go out at their joined poses. The mnode gets
// everything at once (it joins sub-maps itself).
#pragma once

#include <chrono>

#include <functional>
#include <map>
#include <set>
#include <vector>

#include "common/map/map_types.h"
#include "enode/collab/collab_link.h"
#include "enode/merge/joined_map.h"

namespace dslam::enode {

struct CollabEventResult {
  bool reoptimise = false;  // the joined graph changed (merge, peer map, peer pose graph)
};

class CollabState {
 public:
  // `link` may be null (standalone). Not owned.
  CollabState(uint32_t node, CollabLink* link) : node_(node), link_(link), joined_(node) {}

  // Our map as it is now: keyframes with their current poses, and objects.
  using MapSnapshot = std::function<common::MapTransfer()>;

  void OnOwnKeyframe(const common::Keyframe& keyframe);
  void OnOwnObject(const common::VirtualObject& object);
  void OnOptimised(const common::PoseGraph& own_graph);
  // Applies one event to the joined map (loop closures are not this class's: the
  // optimisation thread applies them to the own graph).
  CollabEventResult OnEvent(const CollabEvent& event, const MapSnapshot& snapshot);

  const JoinedMap& joined() const { return joined_; }
  JoinedMap& joined() { return joined_; }
  int merges() const { return static_cast<int>(joined_.Links().size()); }
  // Frame-counter of merge moments, for the AR output: peer objects appear after this.
  const std::vector<uint32_t>& merged_peers() const { return merged_order_; }

 private:
  void SendMap(uint32_t peer, const MapSnapshot& snapshot);
  common::Keyframe InOwnFrame(const common::Keyframe& kf) const;
  bool InFirstMapFrame(common::KeyframeId id) const { return attached_maps_.count(id.node) > 0; }
  // `graph` without the vertices (and their edges) of maps not joined to the first one.
  common::PoseGraph ForPeers(const common::PoseGraph& graph) const;

  uint32_t node_;
  CollabLink* link_;
  JoinedMap joined_;
  // When our map last went to each peer: a connection made before that already has it.
  std::map<uint32_t, std::chrono::steady_clock::time_point> map_sent_at_;
  std::vector<uint32_t> merged_order_;
  // Map ids in the frame of the node's first map (its part of the latest own pose graph).
  std::set<uint32_t> attached_maps_{node_};
  // Own keyframes of maps not joined yet, not sent to peers, by map id.
  std::map<uint32_t, std::vector<common::Keyframe>> held_for_peers_;
};

}  // namespace dslam::enode
