#include "common/net/connection.h"

#include <boost/asio/post.hpp>

#include "common/core/logging.h"

namespace dslam::common {
namespace {

constexpr const char* kModule = "net";
using Clock = std::chrono::steady_clock;

std::string RemoteOf(const boost::asio::ip::tcp::socket& socket) {
  boost::system::error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  if (ec) return "?";
  return endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
}

uint64_t UnixNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace

Connection::Connection(std::unique_ptr<Stream> stream, ConnectionOptions options,
                       uint32_t local_node, std::shared_ptr<SendQueue> queue,
                       std::shared_ptr<LinkStats> stats)
    : stream_(std::move(stream)),
      executor_(stream_->socket().get_executor()),
      timer_(executor_),
      options_(options),
      local_node_(local_node),
      queue_(std::move(queue)),
      stats_(stats ? std::move(stats) : std::make_shared<LinkStats>()),
      remote_(RemoteOf(stream_->socket())),
      decoder_(options.max_frame_bytes),
      assembler_(options.max_message_bytes),
      rate_(options.max_messages_per_s,
            options.max_messages_burst > 0 ? options.max_messages_burst
                                           : options.max_messages_per_s) {
  boost::system::error_code ignored;
  stream_->socket().set_option(boost::asio::ip::tcp::no_delay(true), ignored);
}

Connection::~Connection() = default;

void Connection::Start(EnvelopeHandler on_envelope, CloseHandler on_close) {
  boost::asio::post(executor_, [self = shared_from_this(), on_envelope = std::move(on_envelope),
                                on_close = std::move(on_close)]() mutable {
    self->on_envelope_ = std::move(on_envelope);
    self->on_close_ = std::move(on_close);
    self->started_ = self->last_rx_ = self->last_tx_ = Clock::now();
    self->ArmTimer();
    self->stream_->Handshake([self](const Status& status) { self->OnStreamReady(status); });
  });
}

void Connection::OnStreamReady(const Status& status) {
  if (closed_) return;
  if (!status.ok()) {
    DoClose(status);
    return;
  }
  stream_ready_ = true;
  if (stream_->tls()) {
    transport_ = stream_->Describe();
    peer_common_name_ = stream_->PeerCommonName();
    DSLAM_VLOG(1, kModule) << "TLS with " << remote_ << ": " << transport_;
  }
  DoRead();
  DoWrite();
}

void Connection::SendDirect(Message message) {
  boost::asio::post(executor_, [self = shared_from_this(), message = std::move(message)] {
    self->DoSendDirect(message);
  });
}

void Connection::EnableQueue(uint32_t peer_node) {
  peer_node_.store(peer_node);
  handshaken_.store(true);
  boost::asio::post(executor_, [self = shared_from_this()] {
    self->queue_enabled_ = true;
    self->DoWrite();
  });
}

void Connection::Notify() {
  boost::asio::post(executor_, [self = shared_from_this()] { self->DoWrite(); });
}

void Connection::Close(const Status& reason) {
  boost::asio::post(executor_, [self = shared_from_this(), reason] { self->DoClose(reason); });
}

void Connection::CloseAfterFlush(const Status& reason) {
  boost::asio::post(executor_, [self = shared_from_this(), reason] {
    if (self->closed_) return;
    self->close_after_flush_ = reason;
    if (!self->writing_ && self->direct_.empty()) self->DoClose(reason);
  });
}

void Connection::DoSendDirect(const Message& message) {
  if (closed_) return;
  Envelope envelope{kProtocolVersion, queue_->NextSequence(), local_node_, message};
  auto bytes = Encode(envelope, options_.codec);
  CHECK(bytes.ok()) << "protocol message must encode: " << bytes.message();
  direct_.push_back(std::move(bytes).value());
  DoWrite();
}

void Connection::DoRead() {
  if (closed_ || close_after_flush_) return;
  stream_->ReadSome(boost::asio::buffer(read_buffer_),
                    [self = shared_from_this()](const boost::system::error_code& ec,
                                                size_t bytes) { self->OnRead(ec, bytes); });
}

void Connection::OnRead(const boost::system::error_code& ec, size_t bytes) {
  if (closed_) return;
  if (ec) {
    // A peer that closes with data still unread by it resets the connection instead of
    // ending it: the frame is cut short either way.
    const std::string cut = decoder_.mid_frame() ? " mid-frame" : "";
    if (stream_->IsEndOfStream(ec)) {
      DoClose(Status::Error("peer closed the connection" + cut));
    } else {
      DoClose(Status::Error("read failed" + cut + ": " + stream_->Explain(ec)));
    }
    return;
  }
  // A TLS ClientHello or alert read as a frame header would be a 350+ MB frame: say what
  // it is instead.
  if (first_bytes_ && !stream_->tls() && LooksLikeTls(read_buffer_.data(), bytes)) {
    DoClose(Status::Error("the peer speaks TLS and this link is plain: enable TLS "
                          "(--tls-cert/--tls-key/--tls-ca) on both sides, or on neither"));
    return;
  }
  first_bytes_ = false;
  last_rx_ = Clock::now();
  stats_->bytes_received += bytes;
  std::vector<std::string> frames;
  const Status status = decoder_.Feed(read_buffer_.data(), bytes, &frames);
  for (const std::string& frame : frames) {
    if (closed_) return;
    HandleFrame(frame);
  }
  if (!status.ok()) {
    DoClose(status.WithContext("bad frame"));
    return;
  }
  if (!handshaken_.load() && decoder_.pending_frame_bytes() > options_.max_handshake_frame_bytes) {
    DoClose(Status::Error("bad frame: " + std::to_string(decoder_.pending_frame_bytes()) +
                          "-byte frame before the handshake (limit " +
                          std::to_string(options_.max_handshake_frame_bytes) + ")"));
    return;
  }
  DoRead();
}

void Connection::HandleFrame(const std::string& payload) {
  if (!rate_.Take(Clock::now())) {
    DoClose(Status::Error("message rate limit exceeded (" +
                          std::to_string(static_cast<int>(options_.max_messages_per_s)) +
                          " messages/s)"));
    return;
  }
  if (!handshaken_.load() && payload.size() > options_.max_handshake_frame_bytes) {
    DoClose(Status::Error("bad frame: " + std::to_string(payload.size()) +
                          "-byte frame before the handshake"));
    return;
  }
  auto envelope = Decode(payload);
  if (!envelope.ok()) {
    DoClose(envelope.status().WithContext("malformed message"));
    return;
  }
  if (envelope->protocol_version != kProtocolVersion &&
      !std::holds_alternative<Hello>(envelope->payload)) {
    DoClose(Status::Error("protocol version " + std::to_string(envelope->protocol_version) +
                          ", expected " + std::to_string(kProtocolVersion)));
    return;
  }
  if (queue_enabled_ && envelope->sender != peer_node_.load()) {
    DoClose(Status::Error("message from node " + std::to_string(envelope->sender) +
                          " on the link of node " + std::to_string(peer_node_.load())));
    return;
  }
  stats_->messages_received++;
  if (std::holds_alternative<Heartbeat>(envelope->payload)) return;
  if (auto* fragment = std::get_if<Fragment>(&envelope->payload)) {
    auto whole = assembler_.Add(std::move(*fragment));
    if (!whole.ok()) {
      DoClose(whole.status());
      return;
    }
    if (!whole->has_value()) return;
    auto inner = Decode(**whole);
    if (!inner.ok()) {
      DoClose(inner.status().WithContext("malformed fragmented message"));
      return;
    }
    if (IsControlProtocol(inner->payload) || inner->sender != envelope->sender) {
      DoClose(Status::Error("fragmented message must be data from the same sender"));
      return;
    }
    Dispatch(std::move(inner).value());
    return;
  }
  Dispatch(std::move(envelope).value());
}

void Connection::Dispatch(Envelope envelope) {
  DSLAM_VLOG(2, kModule) << "received " << MessageName(envelope.payload) << " #"
                         << envelope.sequence << " from " << remote_;
  if (on_envelope_) on_envelope_(shared_from_this(), std::move(envelope));
}

void Connection::QueueBulk(OutgoingMessage message) {
  bulk_name_ = message.name;
  if (message.envelope.size() <= options_.fragment_bytes) {
    bulk_parts_.push_back(std::move(message.envelope));
    return;
  }
  for (Fragment& part : SplitIntoFragments(message.envelope, message.sequence,
                                           options_.fragment_bytes)) {
    Envelope envelope{kProtocolVersion, queue_->NextSequence(), local_node_, std::move(part)};
    auto bytes = Encode(envelope, options_.codec);
    CHECK(bytes.ok()) << bytes.message();
    bulk_parts_.push_back(std::move(bytes).value());
  }
}

// Picks the next frame: protocol messages, then commands, then the bulk message in
// progress (one part at a time, so a command waits for at most one part), then new bulk.
bool Connection::NextFrame() {
  std::string next;
  if (!direct_.empty()) {
    next = std::move(direct_.front());
    direct_.pop_front();
  } else if (close_after_flush_ || !queue_enabled_) {
    return false;
  } else if (auto control = queue_->PopControl()) {
    next = std::move(control->envelope);
  } else {
    if (bulk_parts_.empty()) {
      auto bulk = queue_->PopBulk();
      if (!bulk) return false;
      QueueBulk(std::move(*bulk));
    }
    next = std::move(bulk_parts_.front());
    bulk_parts_.pop_front();
  }
  write_header_.clear();
  AppendFrameHeader(next.size(), &write_header_);
  write_payload_ = std::move(next);
  return true;
}

void Connection::DoWrite() {
  if (closed_ || writing_ || !stream_ready_) return;
  if (!NextFrame()) {
    if (close_after_flush_) DoClose(*close_after_flush_);
    return;
  }
  writing_ = true;
  const std::array<boost::asio::const_buffer, 2> buffers = {
      boost::asio::buffer(write_header_), boost::asio::buffer(write_payload_)};
  stream_->Write(
      buffers, [self = shared_from_this()](const boost::system::error_code& ec, size_t bytes) {
        self->writing_ = false;
        if (self->closed_) return;
        if (ec) {
          self->DoClose(Status::Error("write failed: " + self->stream_->Explain(ec)));
          return;
        }
        self->last_tx_ = Clock::now();
        self->stats_->bytes_sent += bytes;
        self->stats_->messages_sent++;
        self->DoWrite();
      });
}

void Connection::ArmTimer() {
  if (closed_) return;
  timer_.expires_after(options_.heartbeat_interval);
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
    if (!ec) self->OnTick();
  });
}

void Connection::OnTick() {
  if (closed_) return;
  const auto now = Clock::now();
  const auto deadline = queue_enabled_ ? options_.timeout : options_.handshake_timeout;
  const auto reference = queue_enabled_ ? last_rx_ : started_;
  if (now - reference > deadline) {
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(deadline).count();
    DoClose(Status::Error(queue_enabled_
                              ? "heartbeat timeout: nothing received for " + std::to_string(ms) +
                                    " ms"
                              : "handshake timeout after " + std::to_string(ms) + " ms"));
    return;
  }
  if (queue_enabled_ && !writing_ && now - last_tx_ >= options_.heartbeat_interval)
    DoSendDirect(Heartbeat{UnixNs()});
  ArmTimer();
}

void Connection::DoClose(const Status& reason) {
  if (closed_) return;
  closed_ = true;
  const uint32_t peer = peer_node_.load();
  DSLAM_LOG(INFO, kModule) << "closing connection " << remote_
                           << (peer ? " (node " + std::to_string(peer) + ")" : std::string())
                           << ": " << reason.message();
  boost::system::error_code ignored;
  // No TLS close_notify: the peer sees the stream end (or, mid-frame, a cut frame).
  stream_->socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
  stream_->socket().close(ignored);
  timer_.cancel();
  direct_.clear();
  bulk_parts_.clear();
  on_envelope_ = nullptr;
  CloseHandler on_close = std::move(on_close_);
  on_close_ = nullptr;
  if (on_close) on_close(shared_from_this(), reason);
}

}  // namespace dslam::common
