// The node's view of the maps it has merged with (DESIGN.md, map merge). Each direct peer
// link carries keyframes and pose graphs in that peer's map frame (a peer forwards what it
// has merged itself, so chains A-B-C let A see C), the relative Sim(3) between the maps from
// the merge command, and the keyframe correspondences. JoinGraph() builds one pose graph in
// the node's own frame: own edges, the peers' edges, one edge per correspondence and one per
// keyframe pair the mnode verified between the merged maps later (AddInterMapEdge)
// (PeerPart() is the peers' share of it, which the optimisation thread solves);
// ApplyOptimised() takes the optimised poses back. Pure data; the collaboration (hub) thread
// owns it (through CollabState) and is its only reader and writer.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct JoinedKeyframePose {
  common::KeyframeId id;
  double timestamp_s = 0;     // 0 when only the peer's pose graph named the keyframe
  common::Sim3d map_from_kf;  // in the node's own map frame
  bool received = false;      // the keyframe itself (image, depth) arrived
};

class JoinedMap {
 public:
  explicit JoinedMap(uint32_t own_node) : own_node_(own_node) {}

  // A merge: the peer's map frame relates to ours by own_map_from_peer_map.
  common::Status AddLink(const common::MergeCommand& command);
  bool HasLink(uint32_t peer) const { return links_.count(peer) > 0; }
  // The merge listener of a linked peer, as its latest merge command gave it.
  std::string PeerAddress(uint32_t peer) const {
    auto it = links_.find(peer);
    return it == links_.end() ? "" : it->second.command.peer_address;
  }
  void SetPeerAddress(uint32_t peer, const std::string& address) {
    if (auto it = links_.find(peer); it != links_.end()) it->second.command.peer_address = address;
  }
  std::vector<uint32_t> Links() const;

  // Data received from a linked peer (in that peer's frame). Unknown peers are refused.
  common::Status AddPeerMap(uint32_t peer, const common::MapTransfer& map);
  common::Status AddPeerKeyframe(uint32_t peer, common::KeyframePtr keyframe);
  common::Status UpdatePeerPoseGraph(uint32_t peer, const common::PoseGraph& graph);
  common::Status UpsertObject(const common::VirtualObject& object);

  // A verified keyframe pair between our map and a merged peer's (or one it forwards),
  // found after the merge: one more edge of the joined graph. The mnode sends a pair again
  // (the merge's correspondences too) when it refits the maps' transform: the latest edge of
  // a pair replaces the earlier one. Refused for a node we have not merged with; false when
  // nothing changed (the pair known already, with the same transform).
  common::Result<bool> AddInterMapEdge(const common::KeyframeCorrespondence& pair);
  size_t NumInterMapEdges() const { return inter_map_.size(); }
  // How far the joined graph has moved a merge since its decision: over the peer's
  // keyframes with an optimised pose, the median distance (our map's units) and angle
  // between where the merge transform put them and where they are now.
  struct Movement {
    int keyframes = 0;
    double translation = 0, rotation_deg = 0;
  };
  Movement MergeMovement(uint32_t peer) const;

  // The peers' part of the joined graph, in our frame: their keyframes at their current
  // poses, their own edges and one edge per merge correspondence (to our keyframes). What
  // the optimisation thread solves beside our own graph (pipeline/messages.h, PeerGraph).
  common::PoseGraph PeerPart() const;
  // PeerPart's edges alone (the peers' own, the merge correspondences, the inter-map edges):
  // what a map view draws, without placing every peer vertex.
  std::vector<common::PoseGraphEdge> PeerEdges() const;
  // One graph in our frame: `own` (our latest pose graph) and PeerPart().
  common::PoseGraph JoinGraph(const common::PoseGraph& own) const;
  // Stores optimised poses of peer keyframes (own vertices are the caller's business).
  void ApplyOptimised(const std::vector<common::PoseGraphVertex>& vertices);

  // Peer keyframes with their poses in our frame.
  std::vector<JoinedKeyframePose> PeerKeyframePoses() const;
  std::optional<common::Sim3d> PeerKeyframePose(common::KeyframeId id) const;
  std::vector<common::KeyframePtr> PeerKeyframes() const;
  const std::map<uint64_t, common::VirtualObject>& objects() const { return objects_; }
  size_t NumPeerKeyframes() const;

 private:
  struct Link {
    common::MergeCommand command;
    std::map<common::KeyframeId, common::KeyframePtr> keyframes;
    std::map<common::KeyframeId, common::Sim3d> peer_poses;  // latest, in the peer frame
    std::vector<common::PoseGraphEdge> edges;                // the peer's own edges
  };
  common::Sim3d PoseInOwnFrame(const Link& link, common::KeyframeId id) const;

  uint32_t own_node_;
  std::map<uint32_t, Link> links_;
  std::map<common::KeyframeId, common::Sim3d> optimised_;  // peer kfs, our frame
  std::map<uint64_t, common::VirtualObject> objects_;
  std::vector<common::KeyframeCorrespondence> inter_map_;  // after the merges, in arrival order
  std::map<std::pair<common::KeyframeId, common::KeyframeId>, size_t> inter_map_index_;  // into inter_map_
};

}  // namespace dslam::enode
