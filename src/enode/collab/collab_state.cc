#include "enode/collab/collab_state.h"

#include <algorithm>

#include "common/core/logging.h"
#include "enode/optimisation/pose_graph_parts.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "merge";

}  // namespace

void CollabState::OnOwnKeyframe(const common::Keyframe& keyframe) {
  if (!link_) return;
  if (InFirstMapFrame(keyframe.id)) {
    link_->SendKeyframe(keyframe);
    return;
  }
  link_->SendKeyframe(keyframe, CollabLink::To::kMnode);
  held_for_peers_[keyframe.id.node].push_back(keyframe);
}

void CollabState::OnOwnObject(const common::VirtualObject& object) {
  (void)joined_.UpsertObject(object);
  if (link_) link_->SendObject(object);
}

void CollabState::OnOptimised(const common::PoseGraph& own_graph) {
  // The first map's part of the graph: the maps joined to it so far.
  PoseGraphParts parts;
  parts.Seed(own_graph);
  const std::map<common::KeyframeId, uint32_t> detached = parts.Detached();
  std::map<common::KeyframeId, common::Sim3d> joined_poses;
  for (const common::PoseGraphVertex& v : own_graph.vertices) {
    if (detached.count(v.id)) continue;
    attached_maps_.insert(v.id.node);
    joined_poses[v.id] = v.map_from_kf;
  }
  if (!link_) return;
  link_->SendPoseGraph(own_graph, CollabLink::To::kMnode);
  // Held keyframes of maps joined now go out first, at their poses in the first map's frame.
  for (auto it = held_for_peers_.begin(); it != held_for_peers_.end();) {
    if (!attached_maps_.count(it->first)) {
      ++it;
      continue;
    }
    DSLAM_LOG(INFO, kModule) << "map " << common::MapName(it->first) << " joined: its "
                             << it->second.size() << " keyframes go to the peers now";
    for (common::Keyframe& kf : it->second) {
      if (auto pose = joined_poses.find(kf.id); pose != joined_poses.end())
        kf.map_from_kf = pose->second;
      link_->SendKeyframe(kf, CollabLink::To::kPeers);
    }
    it = held_for_peers_.erase(it);
  }
  link_->SendPoseGraph(ForPeers(own_graph), CollabLink::To::kPeers);
}

common::PoseGraph CollabState::ForPeers(const common::PoseGraph& graph) const {
  common::PoseGraph out = graph;
  out.vertices.clear();
  out.edges.clear();
  for (const common::PoseGraphVertex& v : graph.vertices)
    if (InFirstMapFrame(v.id)) out.vertices.push_back(v);
  for (const common::PoseGraphEdge& e : graph.edges)
    if (InFirstMapFrame(e.from) && InFirstMapFrame(e.to)) out.edges.push_back(e);
  return out;
}

common::Keyframe CollabState::InOwnFrame(const common::Keyframe& kf) const {
  common::Keyframe out = kf;
  if (auto pose = joined_.PeerKeyframePose(kf.id)) out.map_from_kf = *pose;
  return out;
}

void CollabState::SendMap(uint32_t peer, const MapSnapshot& snapshot) {
  if (!link_) return;
  const auto now = std::chrono::steady_clock::now();
  common::MapTransfer map = snapshot();
  map.pose_graph = ForPeers(map.pose_graph);
  map.keyframes.erase(std::remove_if(map.keyframes.begin(), map.keyframes.end(),
                                     [this](const common::Keyframe& kf) {
                                       return common::MapOwner(kf.id.node) == node_ &&
                                              !InFirstMapFrame(kf.id);
                                     }),
                      map.keyframes.end());
  // What we merged from others travels too, in our frame.
  for (const auto& kf : joined_.PeerKeyframes())
    if (common::MapOwner(kf->id.node) != peer) map.keyframes.push_back(InOwnFrame(*kf));
  for (const auto& [id, object] : joined_.objects()) map.objects.push_back(object);
  const common::Status s = link_->SendToPeer(peer, map, common::Priority::kBulk);
  if (!s.ok()) {
    DSLAM_LOG(WARNING, kModule) << "map to peer " << peer << " not sent: " << s.message();
    return;
  }
  map_sent_at_[peer] = now;
  DSLAM_LOG(INFO, kModule) << "sent our map (" << map.keyframes.size() << " keyframes, "
                           << map.objects.size() << " objects) to peer " << peer;
}

CollabEventResult CollabState::OnEvent(const CollabEvent& event, const MapSnapshot& snapshot) {
  CollabEventResult r;
  // Loop closures change only the own pose graph: the hub hands them to the optimisation
  // thread, which owns it.
  if (std::holds_alternative<common::LoopClosureCommand>(event)) return r;
  if (const auto* merge = std::get_if<common::MergeCommand>(&event)) {
    if (joined_.HasLink(merge->peer_node)) {
      // The mnode sends a merge again when a node connects again. Only a peer that came
      // back at another address (a restarted process) changes anything: connect to it there.
      if (link_ && merge->send_map && merge->peer_address != joined_.PeerAddress(merge->peer_node)) {
        DSLAM_LOG(INFO, kModule) << "peer " << merge->peer_node << " is now at " << merge->peer_address
                                 << ": connecting again";
        joined_.SetPeerAddress(merge->peer_node, merge->peer_address);
        const common::Status c = link_->ConnectPeer(merge->peer_node, merge->peer_address);
        if (!c.ok()) DSLAM_LOG(WARNING, kModule) << "cannot reach peer: " << c.message();
      } else {
        DSLAM_VLOG(1, kModule) << "merge command for peer " << merge->peer_node << " again: already merged";
      }
      return r;
    }
    const common::Status s = joined_.AddLink(*merge);
    if (!s.ok()) {
      DSLAM_LOG(WARNING, kModule) << "merge command refused: " << s.message();
      return r;
    }
    merged_order_.push_back(merge->peer_node);
    DSLAM_LOG(INFO, kModule) << "merge with node " << merge->peer_node << " at " << merge->peer_address
                             << " (" << merge->correspondences.size() << " keyframe pairs)";
    if (link_ && merge->send_map) {
      const common::Status c = link_->ConnectPeer(merge->peer_node, merge->peer_address);
      if (!c.ok()) DSLAM_LOG(WARNING, kModule) << "cannot reach peer: " << c.message();
    } else if (link_ && link_->HasPeer(merge->peer_node)) {
      SendMap(merge->peer_node, snapshot);  // the peer connected before our command came
    }
    r.reoptimise = true;
    return r;
  }
  if (const auto* connected = std::get_if<PeerConnected>(&event)) {
    // Every connection gets the whole map, once: the peer may be a restarted process that
    // lost what we sent before (it drops what it already has).
    const auto sent = map_sent_at_.find(connected->node);
    if (joined_.HasLink(connected->node) && (sent == map_sent_at_.end() || sent->second < connected->at))
      SendMap(connected->node, snapshot);
    return r;
  }
  const auto& pm = std::get<PeerMessage>(event);
  if (!joined_.HasLink(pm.node)) {
    DSLAM_LOG(WARNING, kModule) << common::MessageName(pm.message) << " from node " << pm.node
                                << " before its merge command: ignored";
    return r;
  }
  common::Status s;
  if (const auto* map = std::get_if<common::MapTransfer>(&pm.message)) {
    s = joined_.AddPeerMap(pm.node, *map);
    DSLAM_LOG(INFO, kModule) << "map of node " << pm.node << " received: " << map->keyframes.size()
                             << " keyframes, " << map->objects.size() << " objects";
    r.reoptimise = true;
  } else if (const auto* kf = std::get_if<common::Keyframe>(&pm.message)) {
    s = joined_.AddPeerKeyframe(pm.node, std::make_shared<common::Keyframe>(*kf));
    if (s.ok() && link_)  // forward to our other peers, in our frame
      for (uint32_t other : joined_.Links())
        if (other != pm.node && other != common::MapOwner(kf->id.node) && link_->HasPeer(other))
          (void)link_->SendToPeer(other, InOwnFrame(*kf), common::Priority::kBulk);
  } else if (const auto* graph = std::get_if<common::PoseGraph>(&pm.message)) {
    s = joined_.UpdatePeerPoseGraph(pm.node, *graph);
    r.reoptimise = true;
  } else if (const auto* object = std::get_if<common::VirtualObject>(&pm.message)) {
    s = joined_.UpsertObject(*object);
  }
  if (!s.ok()) DSLAM_LOG(WARNING, kModule) << "from node " << pm.node << ": " << s.message();
  return r;
}

}  // namespace dslam::enode
