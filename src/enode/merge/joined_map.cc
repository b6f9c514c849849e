#include "enode/merge/joined_map.h"

#include "common/core/percentile.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace dslam::enode {
namespace {

// An edge from our keyframe to the peer's, measured by the mnode's features.
common::PoseGraphEdge CorrespondenceEdge(const common::KeyframeCorrespondence& c) {
  common::PoseGraphEdge e;
  e.from = c.own;
  e.to = c.peer;
  e.from_from_to = c.own_from_peer;
  e.information = common::FeatureEdgeInformation(c.inliers);
  return e;
}

}  // namespace

using common::KeyframeId;
using common::Sim3d;
using common::Status;

Status JoinedMap::AddLink(const common::MergeCommand& command) {
  if (command.peer_node == own_node_) return Status::Error("merge command names this node as peer");
  if (!command.own_map_from_peer_map.IsFinite()) return Status::Error("merge transform not finite");
  Link& link = links_[command.peer_node];
  link.command = command;
  return Status::Ok();
}

std::vector<uint32_t> JoinedMap::Links() const {
  std::vector<uint32_t> out;
  for (const auto& [peer, link] : links_) out.push_back(peer);
  return out;
}

Status JoinedMap::AddPeerMap(uint32_t peer, const common::MapTransfer& map) {
  if (!links_.count(peer)) return Status::Error("map from node " + std::to_string(peer) + " without a merge");
  for (const auto& kf : map.keyframes) {
    if (common::MapOwner(kf.id.node) == own_node_) continue;  // our own keyframes relayed back
    DSLAM_RETURN_IF_ERROR(AddPeerKeyframe(peer, std::make_shared<common::Keyframe>(kf)));
  }
  DSLAM_RETURN_IF_ERROR(UpdatePeerPoseGraph(peer, map.pose_graph));
  for (const auto& o : map.objects) DSLAM_RETURN_IF_ERROR(UpsertObject(o));
  return Status::Ok();
}

Status JoinedMap::AddPeerKeyframe(uint32_t peer, common::KeyframePtr kf) {
  auto it = links_.find(peer);
  if (it == links_.end()) return Status::Error("keyframe from node " + std::to_string(peer) + " without a merge");
  if (!kf || common::MapOwner(kf->id.node) == own_node_) return Status::Ok();
  if (!kf->map_from_kf.IsFinite()) return Status::Error("peer keyframe pose not finite");
  it->second.keyframes[kf->id] = kf;
  it->second.peer_poses[kf->id] = kf->map_from_kf;
  return Status::Ok();
}

Status JoinedMap::UpdatePeerPoseGraph(uint32_t peer, const common::PoseGraph& graph) {
  auto it = links_.find(peer);
  if (it == links_.end()) return Status::Error("pose graph from node " + std::to_string(peer) + " without a merge");
  Link& link = it->second;
  for (const auto& v : graph.vertices) {
    if (common::MapOwner(v.id.node) == own_node_) continue;
    if (!v.map_from_kf.IsFinite()) return Status::Error("peer pose graph has a non-finite pose");
    link.peer_poses[v.id] = v.map_from_kf;
  }
  link.edges.clear();
  for (const auto& e : graph.edges)
    if (common::MapOwner(e.from.node) != own_node_ && common::MapOwner(e.to.node) != own_node_) link.edges.push_back(e);
  return Status::Ok();
}

Status JoinedMap::UpsertObject(const common::VirtualObject& object) {
  if (!object.anchor_from_object.IsFinite() || !(object.size > 0))
    return Status::Error("virtual object with a bad pose or size");
  objects_[object.id] = object;
  return Status::Ok();
}

Sim3d JoinedMap::PoseInOwnFrame(const Link& link, KeyframeId id) const {
  auto opt = optimised_.find(id);
  if (opt != optimised_.end()) return opt->second;
  const Sim3d peer_pose = link.peer_poses.at(id);
  // Newer than the last joint optimisation: place it relative to the closest optimised
  // keyframe of the same node (local consistency), else through the merge transform.
  const KeyframeId* best = nullptr;
  for (const auto& [other, pose] : optimised_) {
    if (other.node != id.node || !link.peer_poses.count(other)) continue;
    if (!best || std::abs(static_cast<int64_t>(other.local) - id.local) <
                     std::abs(static_cast<int64_t>(best->local) - id.local))
      best = &other;
  }
  if (best)
    return optimised_.at(*best) * link.peer_poses.at(*best).Inverse() * peer_pose;
  return link.command.own_map_from_peer_map * peer_pose;
}

common::Result<bool> JoinedMap::AddInterMapEdge(const common::KeyframeCorrespondence& pair) {
  if (common::MapOwner(pair.own.node) != own_node_ || common::MapOwner(pair.peer.node) == own_node_)
    return Status::Error("edge " + pair.own.ToString() + " - " + pair.peer.ToString() +
                         " is not between our map and a peer's");
  if (!pair.own_from_peer.IsFinite()) return Status::Error("edge between the maps not finite");
  const uint32_t owner = common::MapOwner(pair.peer.node);
  bool known = links_.count(owner) > 0;
  for (const auto& [peer, link] : links_) known |= link.peer_poses.count(pair.peer) > 0;
  if (!known) return Status::Error("edge to node " + std::to_string(owner) + ", which is not merged with us");
  auto [it, added] = inter_map_index_.insert({{pair.own, pair.peer}, inter_map_.size()});
  if (added) {
    inter_map_.push_back(pair);
    return true;
  }
  // Known: the mnode refitted the maps' transform and sent the pair again with it.
  common::KeyframeCorrespondence& existing = inter_map_[it->second];
  if (existing.inliers == pair.inliers && existing.own_from_peer.ToMatrix() == pair.own_from_peer.ToMatrix()) return false;
  existing = pair;
  return true;
}

JoinedMap::Movement JoinedMap::MergeMovement(uint32_t peer) const {
  Movement m;
  auto it = links_.find(peer);
  if (it == links_.end()) return m;
  const Link& link = it->second;
  std::vector<double> moved, turned;
  for (const auto& [id, peer_pose] : link.peer_poses) {
    auto opt = optimised_.find(id);
    if (opt == optimised_.end()) continue;
    const Sim3d decided = link.command.own_map_from_peer_map * peer_pose;
    moved.push_back((opt->second.translation - decided.translation).norm());
    turned.push_back(Eigen::AngleAxisd(decided.rotation.inverse() * opt->second.rotation).angle() * 180.0 / M_PI);
  }
  m.keyframes = static_cast<int>(moved.size());
  m.translation = common::Percentile(moved, 0.5);
  m.rotation_deg = common::Percentile(turned, 0.5);
  return m;
}

common::PoseGraph JoinedMap::PeerPart() const {
  common::PoseGraph g;
  g.node = own_node_;
  std::map<KeyframeId, bool> present;
  for (const auto& [peer, link] : links_) {
    for (const auto& [id, pose] : link.peer_poses) {
      if (present.count(id)) continue;
      g.vertices.push_back({id, PoseInOwnFrame(link, id)});
      present[id] = true;
    }
  }
  g.edges = PeerEdges();
  return g;
}

std::vector<common::PoseGraphEdge> JoinedMap::PeerEdges() const {
  std::vector<common::PoseGraphEdge> edges;
  for (const auto& [peer, link] : links_) {
    for (const auto& e : link.edges) edges.push_back(e);
    for (const auto& c : link.command.correspondences)  // unless a later fit has replaced it
      if (!inter_map_index_.count({c.own, c.peer})) edges.push_back(CorrespondenceEdge(c));
  }
  for (const auto& c : inter_map_) edges.push_back(CorrespondenceEdge(c));  // as the merge's own
  return edges;
}

common::PoseGraph JoinedMap::JoinGraph(const common::PoseGraph& own) const {
  common::PoseGraph g = own;
  std::map<KeyframeId, bool> present;
  for (const auto& v : own.vertices) present[v.id] = true;
  const common::PoseGraph peers = PeerPart();
  for (const auto& v : peers.vertices)
    if (!present.count(v.id)) g.vertices.push_back(v);
  g.edges.insert(g.edges.end(), peers.edges.begin(), peers.edges.end());
  return g;
}

void JoinedMap::ApplyOptimised(const std::vector<common::PoseGraphVertex>& vertices) {
  for (const auto& v : vertices)
    if (common::MapOwner(v.id.node) != own_node_) optimised_[v.id] = v.map_from_kf;
}

std::vector<JoinedKeyframePose> JoinedMap::PeerKeyframePoses() const {
  std::vector<JoinedKeyframePose> out;
  for (const auto& [peer, link] : links_)
    for (const auto& [id, pose] : link.peer_poses) {
      auto kf = link.keyframes.find(id);
      const bool received = kf != link.keyframes.end();
      out.push_back({id, received ? kf->second->timestamp_s : 0.0, PoseInOwnFrame(link, id), received});
    }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  return out;
}

std::optional<Sim3d> JoinedMap::PeerKeyframePose(KeyframeId id) const {
  for (const auto& [peer, link] : links_)
    if (link.peer_poses.count(id)) return PoseInOwnFrame(link, id);
  return std::nullopt;
}

std::vector<common::KeyframePtr> JoinedMap::PeerKeyframes() const {
  std::vector<common::KeyframePtr> out;
  for (const auto& [peer, link] : links_)
    for (const auto& [id, kf] : link.keyframes) out.push_back(kf);
  return out;
}

size_t JoinedMap::NumPeerKeyframes() const {
  size_t n = 0;
  for (const auto& [peer, link] : links_) n += link.peer_poses.size();
  return n;
}

}  // namespace dslam::enode
