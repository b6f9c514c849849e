// One TCP link carrying framed Envelopes (docs/protocol.md). Everything runs on the
// connection's own strand; the public methods may be called from any thread and only post
// to it. Received envelopes go to the owner's handler, on the strand: the handler must not
// block (push to a queue). Any framing/decode error, protocol violation or heartbeat
// timeout closes this one connection with a log line saying why. Over TLS
// (ConnectionOptions::tls) the TLS handshake comes first: nothing is read or written as
// frames before it has completed, and its failure closes the connection with the reason.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/core/status.h"
#include "common/net/fragment_assembler.h"
#include "common/net/frame.h"
#include "common/net/rate_limiter.h"
#include "common/net/send_queue.h"
#include "common/net/stream.h"
#include "common/wire/codec.h"

namespace dslam::common {

struct ConnectionOptions {
  size_t max_frame_bytes = kDefaultMaxFrameBytes;
  size_t max_message_bytes = size_t{512} << 20;  // reassembled fragmented messages
  size_t fragment_bytes = size_t{256} << 10;     // bulk messages are split into such parts
  std::chrono::milliseconds heartbeat_interval{1000};
  std::chrono::milliseconds timeout{5000};            // nothing received for so long: close
  std::chrono::milliseconds handshake_timeout{5000};  // hello / hello_ack must arrive by then
  // Frames before the handshake completes (hello, auth) are small: a larger one closes the
  // link before it is buffered, so an unauthenticated peer cannot make us hold 64 MiB.
  size_t max_handshake_frame_bytes = size_t{64} << 10;
  // Token bucket over received frames (heartbeats and fragments included); 0 = no limit.
  // Excess closes the connection with a log line.
  double max_messages_per_s = 0;
  double max_messages_burst = 0;  // bucket size; <= 0: one second's worth
  // Shared key (LoadKeyFile); empty: no authentication (trusted networks only). Both sides
  // must agree: a keyed server refuses keyless clients, a keyed client leaves keyless servers.
  std::string auth_key;
  // TLS contexts (TlsContext::Load); null: plain TCP. Both sides must agree: a TLS side and
  // a plain side fail at the TLS handshake / first frame, with a log line that says so.
  // Independent of auth_key (the shared-key handshake runs inside TLS when both are set).
  std::shared_ptr<TlsContext> tls;
  CodecOptions codec;
  SendQueueOptions queue;
};

// Counters of one link (or of a client across reconnects). Any thread may read them.
struct LinkStats {
  std::atomic<uint64_t> messages_sent{0}, bytes_sent{0};
  std::atomic<uint64_t> messages_received{0}, bytes_received{0};
  std::atomic<uint64_t> bulk_dropped{0};
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using Ptr = std::shared_ptr<Connection>;
  using EnvelopeHandler = std::function<void(const Ptr&, Envelope)>;
  using CloseHandler = std::function<void(const Ptr&, const Status&)>;

  // `stream`'s socket must be connected and bound to a strand executor (MakeStream with
  // options.tls).
  Connection(std::unique_ptr<Stream> stream, ConnectionOptions options, uint32_t local_node,
             std::shared_ptr<SendQueue> queue, std::shared_ptr<LinkStats> stats);
  ~Connection();

  // Starts the TLS handshake (if any), then reading, and the heartbeat/timeout timer (the
  // handshake timeout covers the TLS handshake too). Heartbeats and Fragments are handled
  // here; every other envelope goes to `on_envelope`. `on_close` runs once. Messages given
  // to SendDirect before the TLS handshake completes wait for it.
  void Start(EnvelopeHandler on_envelope, CloseHandler on_close);
  // Writes a protocol message (hello, ack, refuse) before anything from the queue.
  void SendDirect(Message message);
  // Handshake done: start draining the send queue and sending heartbeats; from now on
  // every envelope must come from `peer_node`.
  void EnableQueue(uint32_t peer_node);
  // The send queue has new messages.
  void Notify();
  void Close(const Status& reason);
  // Writes what SendDirect queued (e.g. a refusal), then closes.
  void CloseAfterFlush(const Status& reason);

  const std::string& remote() const { return remote_; }
  uint32_t peer_node() const { return peer_node_.load(); }
  const std::shared_ptr<SendQueue>& queue() const { return queue_; }
  // "plain", or the TLS version and cipher. Strand only (e.g. from the envelope handler):
  // set when the TLS handshake completes, before anything is received.
  const std::string& transport() const { return transport_; }
  // The peer certificate's subject CN (Stream::PeerCommonName); empty without one. Strand
  // only, set with transport().
  const std::string& peer_common_name() const { return peer_common_name_; }
  const LinkStats& stats() const { return *stats_; }

 private:
  void OnStreamReady(const Status& status);
  void DoRead();
  void OnRead(const boost::system::error_code& ec, size_t bytes);
  void HandleFrame(const std::string& payload);
  void Dispatch(Envelope envelope);
  void DoWrite();
  bool NextFrame();
  void QueueBulk(OutgoingMessage message);
  void ArmTimer();
  void OnTick();
  void DoSendDirect(const Message& message);
  void DoClose(const Status& reason);

  const std::unique_ptr<Stream> stream_;
  const boost::asio::any_io_executor executor_;  // the strand
  boost::asio::steady_timer timer_;
  const ConnectionOptions options_;
  const uint32_t local_node_;
  const std::shared_ptr<SendQueue> queue_;
  const std::shared_ptr<LinkStats> stats_;
  const std::string remote_;
  std::atomic<uint32_t> peer_node_{0};
  // Set by EnableQueue at once (the owner calls it from its handler, on the strand), so the
  // handshake frame cap stops applying to the very next frame.
  std::atomic<bool> handshaken_{false};

  // Strand state.
  EnvelopeHandler on_envelope_;
  CloseHandler on_close_;
  FrameDecoder decoder_;
  FragmentAssembler assembler_;
  TokenBucket rate_;
  std::array<char, 64 * 1024> read_buffer_{};
  std::deque<std::string> direct_;      // encoded envelopes written first
  std::deque<std::string> bulk_parts_;  // encoded fragments of the bulk message in progress
  const char* bulk_name_ = "";
  std::string write_header_, write_payload_;
  std::string transport_ = "plain";
  std::string peer_common_name_;
  bool stream_ready_ = false;  // TLS handshake done (at once when plain)
  bool first_bytes_ = true;    // nothing received yet
  bool writing_ = false;
  bool queue_enabled_ = false;
  bool closed_ = false;
  std::optional<Status> close_after_flush_;
  std::chrono::steady_clock::time_point started_, last_rx_, last_tx_;
};

}  // namespace dslam::common
