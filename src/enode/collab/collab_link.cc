#include "enode/collab/collab_link.h"

#include <algorithm>

#include "common/core/logging.h"
#include "common/net/auth.h"
#include "common/net/endpoint.h"
#include "common/wire/codec.h"

namespace dslam::enode {
namespace {

// The mnode matches features and reads their depth sigma: no image, no depth.
common::CodecOptions MnodeCodec(const CollabLinkOptions& o) {
  common::CodecOptions codec = o.codec;
  codec.depth.features_only = !o.mnode_pixels;
  return codec;
}

// Peers place, show and forward keyframes, never match them: no descriptors.
common::CodecOptions PeerCodec(const CollabLinkOptions& o) {
  common::CodecOptions codec = o.codec;
  codec.depth.without_descriptors = !o.peer_descriptors;
  return codec;
}

constexpr const char* kModule = "collab";
constexpr const char* kOverloaded = "enode overloaded (collaboration queue full)";

// For the log line of a refused event.
std::string EventName(const CollabEvent& event) {
  if (const auto* m = std::get_if<PeerMessage>(&event)) return common::MessageName(m->message);
  if (std::holds_alternative<PeerConnected>(event)) return "connection";
  if (const auto* lc = std::get_if<common::LoopClosureCommand>(&event))
    return "loop closure " + lc->a.ToString() + " - " + lc->b.ToString() +
           " (the mnode does not send it again: lost)";
  return "merge command (the mnode sends it again on the next connection)";
}
}  // namespace

bool CollabLink::Deliver(Source source, uint32_t node, CollabEvent event) {
  const auto key = std::make_pair(source, node);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_.count(key)) return false;  // the rest of a connection being closed
  }
  const std::string what = EventName(event);  // before the sink takes the event
  if (sink_(std::move(event))) return true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_.insert(key);
  }
  // Nothing later from this connection may overtake what was lost: it closes, and the next
  // connection starts with the whole map again (PeerConnected) or the mnode's merges again.
  const std::string from =
      source == Source::kMnode ? std::string("the mnode") : "peer " + std::to_string(node);
  DSLAM_LOG(WARNING, kModule) << "collaboration queue full: " << what << " from " << from
                              << " not taken; closing that connection";
  switch (source) {
    case Source::kMnode:
      mnode_->Disconnect(kOverloaded);
      break;
    case Source::kIncomingPeer:
      peer_server_.Disconnect(node, kOverloaded);
      break;
    case Source::kOutgoingPeer: {
      std::lock_guard<std::mutex> lock(mutex_);
      if (auto it = peer_clients_.find(node); it != peer_clients_.end())
        it->second->Disconnect(kOverloaded);
      break;
    }
  }
  return false;
}

void CollabLink::Reopened(Source source, uint32_t node) {
  std::lock_guard<std::mutex> lock(mutex_);
  closing_.erase(std::make_pair(source, node));
}

common::Status CollabLink::Start(const CollabLinkOptions& options, Sink sink) {
  options_ = options;
  sink_ = std::move(sink);
  if (!options.key_file.empty()) {
    auto key = common::LoadKeyFile(options.key_file);
    if (!key.ok()) return key.status().WithContext("--key-file");
    auth_key_ = std::move(key).value();
  }
  common::ServerOptions server;
  server.host = options.listen_host;
  server.port = static_cast<uint16_t>(options.listen_port);
  server.node_id = options.node_id;
  server.role = common::NodeRole::kEnode;
  server.accepted_roles = {common::NodeRole::kEnode};
  server.connection.auth_key = auth_key_;
  server.connection.tls = options.tls;
  server.connection.codec = PeerCodec(options);
  common::ServerCallbacks callbacks;
  callbacks.on_connected = [this](const common::PeerInfo& peer) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      incoming_peers_.push_back(peer.node_id);
    }
    DSLAM_LOG(INFO, kModule) << "peer " << peer.node_id << " connected from " << peer.remote;
    Reopened(Source::kIncomingPeer, peer.node_id);
    Deliver(Source::kIncomingPeer, peer.node_id, PeerConnected{peer.node_id});
  };
  callbacks.on_message = [this](const common::PeerInfo& peer, common::Envelope e) {
    Deliver(Source::kIncomingPeer, peer.node_id, PeerMessage{peer.node_id, std::move(e.payload)});
  };
  callbacks.on_disconnected = [this](const common::PeerInfo& peer, const common::Status& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    incoming_peers_.erase(std::remove(incoming_peers_.begin(), incoming_peers_.end(), peer.node_id),
                          incoming_peers_.end());
    DSLAM_LOG(INFO, kModule) << "peer " << peer.node_id << " left: " << why.message()
                             << " (its map stays merged)";
  };
  DSLAM_RETURN_IF_ERROR(peer_server_.Start(server, std::move(callbacks)));
  listen_address_ = options.listen_host + ":" + std::to_string(peer_server_.port());
  started_ = true;

  if (!options.mnode.empty()) {
    auto endpoint = common::ParseHostPort(options.mnode);
    if (!endpoint.ok()) return endpoint.status().WithContext("--mnode");
    mnode_ = std::make_unique<common::MnodeLink>();
    common::MnodeLink::Handlers handlers;
    handlers.on_loop_closure = [this](common::LoopClosureCommand c) {
      Deliver(Source::kMnode, 0, std::move(c));
    };
    handlers.on_merge = [this](common::MergeCommand c) {
      Deliver(Source::kMnode, 0, std::move(c));
    };
    handlers.on_link_state = [this](bool up) {
      DSLAM_LOG(INFO, kModule) << (up ? "connected to the mnode"
                                      : "mnode link down (reconnecting)");
      if (up) Reopened(Source::kMnode, 0);
    };
    common::MnodeLinkOptions link_options;
    link_options.key_file = options.key_file;
    link_options.connection.tls = options.tls;
    link_options.connection.codec = MnodeCodec(options);
    DSLAM_RETURN_IF_ERROR(mnode_->Start(endpoint->host, endpoint->port, options.node_id,
                                        listen_address_, handlers, link_options));
  }
  DSLAM_LOG(INFO, kModule) << "merge listener on " << listen_address_
                           << (mnode_ ? ", mnode " + options.mnode : ", standalone")
                           << (options.tls ? ", TLS (" + options.tls->summary() + ")"
                                           : ", plain TCP");
  return common::Status::Ok();
}

void CollabLink::Stop() {
  if (!started_) return;
  started_ = false;
  if (mnode_) mnode_->Stop();
  std::map<uint32_t, std::unique_ptr<common::Client>> clients;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    clients.swap(peer_clients_);
  }
  for (auto& [peer, client] : clients) client->Stop();
  peer_server_.Stop();
}

common::Status CollabLink::ConnectPeer(uint32_t peer, const std::string& address) {
  auto endpoint = common::ParseHostPort(address);
  if (!endpoint.ok()) return endpoint.status().WithContext("peer address");
  auto client = std::make_unique<common::Client>();
  common::ClientOptions o;
  o.host = endpoint->host;
  o.port = endpoint->port;
  o.node_id = options_.node_id;
  o.role = common::NodeRole::kEnode;
  o.listen_address = listen_address_;
  o.connection.auth_key = auth_key_;
  o.connection.tls = options_.tls;
  o.connection.codec = PeerCodec(options_);
  common::ClientCallbacks callbacks;
  callbacks.on_connected = [this, peer](const common::HelloAck&) {
    DSLAM_LOG(INFO, kModule) << "connected to peer " << peer;
    Reopened(Source::kOutgoingPeer, peer);
    Deliver(Source::kOutgoingPeer, peer, PeerConnected{peer});
  };
  callbacks.on_message = [this, peer](common::Envelope e) {
    Deliver(Source::kOutgoingPeer, peer, PeerMessage{peer, std::move(e.payload)});
  };
  DSLAM_RETURN_IF_ERROR(client->Start(o, std::move(callbacks)));
  std::lock_guard<std::mutex> lock(mutex_);
  peer_clients_[peer] = std::move(client);
  return common::Status::Ok();
}

bool CollabLink::HasPeer(uint32_t peer) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return peer_clients_.count(peer) ||
         std::find(incoming_peers_.begin(), incoming_peers_.end(), peer) != incoming_peers_.end();
}

common::Status CollabLink::SendToPeer(uint32_t peer, const common::Message& message,
                                      common::Priority priority, size_t* queued_bytes) {
  common::Client* client = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = peer_clients_.find(peer);
    if (it != peer_clients_.end()) client = it->second.get();
  }
  size_t bytes = 0;
  const common::Status sent = client ? client->Send(message, priority, 0, &bytes)
                                     : peer_server_.Send(peer, message, priority, 0, &bytes);
  if (sent.ok()) {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.bytes_to_peers += bytes;
  }
  if (queued_bytes) *queued_bytes = sent.ok() ? bytes : 0;
  return sent;
}

void CollabLink::SendToPeers(const common::Message& message, common::Priority priority,
                             std::vector<double>* sizes) {
  std::vector<uint32_t> peers;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [peer, client] : peer_clients_) peers.push_back(peer);
    for (uint32_t p : incoming_peers_)
      if (!peer_clients_.count(p)) peers.push_back(p);
  }
  for (uint32_t p : peers) {
    size_t bytes = 0;
    const common::Status s = SendToPeer(p, message, priority, &bytes);
    if (!s.ok()) DSLAM_LOG(WARNING, kModule) << "to peer " << p << ": " << s.message();
    else if (sizes) sizes->push_back(static_cast<double>(bytes));
  }
}

void CollabLink::SendKeyframe(const common::Keyframe& full, To to) {
  const common::Keyframe keyframe = common::WithConfidentDepthOnly(full, options_.wire_depth_confidence_t);
  if (mnode_ && to != To::kPeers) {
    size_t bytes = 0;
    const bool queued = mnode_->SendKeyframe(keyframe, &bytes);
    std::lock_guard<std::mutex> lock(mutex_);
    if (queued) {
      stats_.keyframe_bytes.push_back(static_cast<double>(bytes));
      stats_.bytes_to_mnode += bytes;
    } else {
      ++stats_.keyframes_dropped;
    }
  }
  if (to == To::kMnode) return;
  std::vector<double> sizes;
  SendToPeers(keyframe, common::Priority::kBulk, &sizes);
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.peer_keyframe_bytes.insert(stats_.peer_keyframe_bytes.end(), sizes.begin(), sizes.end());
}

void CollabLink::SendPoseGraph(const common::PoseGraph& graph, To to) {
  if (mnode_ && to != To::kPeers) {
    size_t bytes = 0;
    if (mnode_->SendPoseGraph(graph, &bytes)) {
      std::lock_guard<std::mutex> lock(mutex_);
      stats_.bytes_to_mnode += bytes;
    }
  }
  if (to != To::kMnode) SendToPeers(graph, common::Priority::kBulk);
}

void CollabLink::SendObject(const common::VirtualObject& object) {
  if (mnode_) {
    size_t bytes = 0;
    if (mnode_->SendVirtualObject(object, &bytes)) {
      std::lock_guard<std::mutex> lock(mutex_);
      stats_.bytes_to_mnode += bytes;
    }
  }
  SendToPeers(object, common::Priority::kControl);
}

CollabStats CollabLink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace dslam::enode
