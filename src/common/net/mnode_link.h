// The enode's link to the mnode: a small, non-blocking API over Client.
//
//   MnodeLink link;
//   MnodeLink::Handlers handlers;
//   handlers.on_loop_closure = [&](LoopClosureCommand c) { input_queue.Push(...); };
//   handlers.on_merge = [&](MergeCommand c) { input_queue.Push(...); };
//   Status s = link.Start("127.0.0.1", 5555, /*node_id=*/1, "10.0.0.5:6001", handlers);
//   link.SendKeyframe(kf);     // returns at once (the enode calls it on its hub thread)
//   link.SendPoseGraph(graph); // newest graph replaces a queued one
//   link.Stop();               // joins the io thread
//
// Threads: Send* may be called from any thread; they encode the message (PNG, depth
// quantisation: a few ms for 640x480) on the calling thread and queue it. When the bulk
// queue is full (mnode slow or down) the keyframe is dropped, with a WARNING log line, and
// Send* returns false. Commands from the mnode are never dropped: every command received is
// passed to its handler, on the link's io thread, in arrival order; handlers must not block
// (push to a queue). The link reconnects with exponential backoff when the mnode restarts.
// Delivery is reliable (docs/protocol.md, "Delivery"): keyframes and pose graphs stay in a
// sequenced outbox (bounded by messages and bytes) until the mnode acknowledges them, and
// the unacknowledged backlog is sent again after every reconnect; the mnode drops
// duplicates. With `key_file` the handshake is authenticated (docs/protocol.md); with
// `connection.tls` (a TlsContext loaded for connecting) the link runs over TLS.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "common/net/client.h"

namespace dslam::common {

struct MnodeLinkOptions {
  // Bound of queued (and, when reliable, of unacknowledged) keyframes and pose graphs.
  size_t max_queued_keyframes = 64;
  bool reliable = true;              // sequenced outbox with acknowledgements
  OutboxOptions outbox;              // bound of sent-but-unacknowledged messages
  std::string key_file;              // shared key (LoadKeyFile); "" = connection.auth_key
  ConnectionOptions connection;
  std::chrono::milliseconds initial_backoff{100};
  std::chrono::milliseconds max_backoff{5000};
};

class MnodeLink {
 public:
  struct Handlers {
    std::function<void(LoopClosureCommand)> on_loop_closure;
    std::function<void(MergeCommand)> on_merge;
    std::function<void(bool connected)> on_link_state;  // optional
  };

  MnodeLink() = default;
  ~MnodeLink() { Stop(); }
  MnodeLink(const MnodeLink&) = delete;
  MnodeLink& operator=(const MnodeLink&) = delete;

  // Returns at once; connecting happens in the background. `listen_address` is where this
  // enode accepts peer-to-peer merge connections (sent to the mnode in Hello).
  Status Start(const std::string& host, uint16_t port, uint32_t node_id,
               const std::string& listen_address, Handlers handlers,
               const MnodeLinkOptions& options = {});
  // False when the message was not queued (queue full, not started, not encodable). When
  // queued and `queued_bytes` is set, it gets the encoded size (Client::Send).
  bool SendKeyframe(const Keyframe& keyframe, size_t* queued_bytes = nullptr);
  bool SendPoseGraph(const PoseGraph& pose_graph, size_t* queued_bytes = nullptr);
  bool SendVirtualObject(const VirtualObject& object, size_t* queued_bytes = nullptr);
  bool connected() const { return client_.connected(); }
  // True after a permanent refusal (wrong key, bad node id): the link no longer reconnects.
  bool failed() const { return client_.failed(); }
  size_t unacked_messages() const { return client_.unacked_messages(); }
  size_t unacked_bytes() const { return client_.unacked_bytes(); }
  const LinkStats& stats() const { return client_.stats(); }
  // Closes the current connection (the link connects again; the mnode resends what it must).
  void Disconnect(const std::string& why) { client_.Disconnect(why); }
  void Stop() { client_.Stop(); }

 private:
  bool Queue(const Message& message, Priority priority, uint64_t coalesce_key,
             const std::string& what, size_t* queued_bytes);

  Client client_;
  Handlers handlers_;
};

}  // namespace dslam::common
