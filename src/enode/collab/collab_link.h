// The enode's network side (DESIGN.md): the link to the mnode (keyframes and pose graphs
// out, commands in) and the peer-to-peer map-merge links (a listener every peer can reach,
// plus outgoing connections to peers named by merge commands). Transport only: every
// message is encoded once per destination, by that link's common::Client / common::Server,
// which also report the bytes they queued (CollabStats).
// Threads: ConnectPeer and Send* run on the collaboration (hub) thread, Start and Stop on
// the hub's owner before and after that thread; stats() and HasPeer on any thread.
// Everything received becomes a CollabEvent handed to the sink on an io thread; the sink
// never blocks (the hub's TryPush). An event the sink cannot take closes the connection it
// came from, with a log line, and drops the rest of what that connection had already
// delivered: the next connection starts over (peers send their whole map on every
// connection; the mnode sends its merge commands again, not its loop closures: one refused
// so is lost, and the log line says which). Other links go on.
#pragma once

#include <chrono>

#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "common/net/client.h"
#include "common/net/mnode_link.h"
#include "common/net/server.h"
#include "common/net/tls.h"
#include "common/wire/codec.h"

namespace dslam::enode {

struct PeerConnected {
  uint32_t node = 0;
  std::chrono::steady_clock::time_point at = std::chrono::steady_clock::now();
};
struct PeerMessage {
  uint32_t node = 0;
  common::Message message;  // MapTransfer, Keyframe, PoseGraph or VirtualObject
};
using CollabEvent =
    std::variant<common::LoopClosureCommand, common::MergeCommand, PeerConnected, PeerMessage>;

struct CollabLinkOptions {
  uint32_t node_id = 0;
  std::string mnode;                  // host:port; empty = standalone (no mnode link)
  std::string listen_host = "127.0.0.1";  // where peers reach our merge listener
  int listen_port = 0;                // 0 = ephemeral
  // Shared key (--key-file): authenticates the mnode link and peer-to-peer links.
  std::string key_file;
  // TLS for the mnode link and the peer-to-peer links (TlsContext::Load with
  // kAcceptAndConnect: the merge listener accepts, the other links connect); null: plain.
  std::shared_ptr<common::TlsContext> tls;
  // Keyframes leave with the depth of confident pixels only (V < T * D, the features'
  // criterion): the receivers match features and place peers' maps; unconverged depth
  // would triple the bytes on the wire. 0 sends all semi-dense pixels.
  double wire_depth_confidence_t = 0.01;
  // How keyframes are encoded for the mnode and the peers: features kept, SIFT bits per
  // component, ... (enode --wire-features, --wire-descriptor-bits; docs/descriptors.md).
  common::CodecOptions codec;
  // The mnode gets keyframes without image and depth (codec.depth.features_only): it matches
  // features and reads their depth sigma, never pixels; about half the bytes. true: the
  // image and depth go to the mnode too (enode --mnode-pixels).
  bool mnode_pixels = false;
  // Peers get keyframes with image and depth but without descriptors
  // (codec.depth.without_descriptors): they never match a received keyframe. true: with
  // descriptors (enode --peer-descriptors).
  bool peer_descriptors = false;
};

// Encoded bytes of the messages the links queued (the net layer's count), over the run.
struct CollabStats {
  std::vector<double> keyframe_bytes;  // encoded size of each keyframe queued for the mnode
  std::vector<double> peer_keyframe_bytes;  // of each keyframe queued for a peer (with pixels)
  uint64_t bytes_to_mnode = 0;
  uint64_t bytes_to_peers = 0;
  uint64_t keyframes_dropped = 0;  // not queued for the mnode (its link's bound was full)
};

class CollabLink {
 public:
  // On an io thread; must not block. False: the event was not taken (queue full).
  using Sink = std::function<bool(CollabEvent)>;

  CollabLink() = default;
  ~CollabLink() { Stop(); }
  CollabLink(const CollabLink&) = delete;
  CollabLink& operator=(const CollabLink&) = delete;

  common::Status Start(const CollabLinkOptions& options, Sink sink);
  void Stop();

  // Connects to a peer's merge listener (the side that sends its map connects).
  common::Status ConnectPeer(uint32_t peer, const std::string& address);
  bool HasPeer(uint32_t peer) const;

  // Who gets an own keyframe or pose graph: the mnode knows sub-maps (it joins them itself),
  // peers only take what is in the frame they merged with.
  enum class To { kMnodeAndPeers, kMnode, kPeers };
  // To the mnode and/or every connected peer.
  void SendKeyframe(const common::Keyframe& keyframe, To to = To::kMnodeAndPeers);
  void SendPoseGraph(const common::PoseGraph& graph, To to = To::kMnodeAndPeers);
  void SendObject(const common::VirtualObject& object);
  // To one peer.
  common::Status SendToPeer(uint32_t peer, const common::Message& message, common::Priority priority,
                            size_t* queued_bytes = nullptr);

  std::string listen_address() const { return listen_address_; }
  bool has_mnode() const { return mnode_ != nullptr; }
  CollabStats stats() const;

 private:
  // Where an event came from: the connection that closes when the sink refuses it.
  enum class Source { kMnode, kIncomingPeer, kOutgoingPeer };
  // Hands `event` to the sink; on refusal closes the connection (Source, node). Io threads.
  bool Deliver(Source source, uint32_t node, CollabEvent event);
  // A new connection (Source, node) is up: its events are taken again.
  void Reopened(Source source, uint32_t node);
  // `sizes`: if given, receives the encoded size of each message queued.
  void SendToPeers(const common::Message& message, common::Priority priority,
                   std::vector<double>* sizes = nullptr);

  CollabLinkOptions options_;
  Sink sink_;
  std::unique_ptr<common::MnodeLink> mnode_;
  common::Server peer_server_;
  std::string listen_address_;
  std::string auth_key_;  // empty: links are not authenticated
  mutable std::mutex mutex_;
  std::map<uint32_t, std::unique_ptr<common::Client>> peer_clients_;  // guarded by mutex_
  std::vector<uint32_t> incoming_peers_;                              // guarded by mutex_
  CollabStats stats_;                                                 // guarded by mutex_
  std::set<std::pair<Source, uint32_t>> closing_;  // guarded by mutex_: overflowed, closing
  bool started_ = false;
};

}  // namespace dslam::enode
