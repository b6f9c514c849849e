#include "common/net/client.h"

#include <algorithm>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>

#include "common/core/logging.h"
#include "common/net/auth.h"

namespace dslam::common {
namespace {
constexpr const char* kModule = "net-client";
namespace asio = boost::asio;
}  // namespace

Client::~Client() { Stop(); }

Status Client::Start(const ClientOptions& options, ClientCallbacks callbacks) {
  CHECK(!io_) << "Client::Start called twice";
  if (!IsValidNodeId(options.node_id))
    return Status::Error("invalid node id " + std::to_string(options.node_id));
  if (options.connection.tls && !options.connection.tls->connecting())
    return Status::Error("TLS context not loaded for connecting");
  options_ = options;
  callbacks_ = std::move(callbacks);
  backoff_ = options.initial_backoff;
  SendQueueOptions queue = options.connection.queue;
  if (options.reliable) {
    // Every queued bulk message is also in the outbox: the outbox is the bound.
    queue.max_bulk_messages = std::max(queue.max_bulk_messages, options.outbox.max_messages);
    queue.max_bulk_bytes = std::max(queue.max_bulk_bytes, options.outbox.max_bytes);
    outbox_ = std::make_unique<Outbox>(options.outbox);
  }
  queue_ = std::make_shared<SendQueue>(queue);
  io_ = std::make_unique<IoThreads>(1);
  auto strand = asio::make_strand(io_->context());
  resolver_ = std::make_unique<asio::ip::tcp::resolver>(strand);
  retry_timer_ = std::make_unique<asio::steady_timer>(strand);
  asio::post(retry_timer_->get_executor(), [this] { Connect(); });
  return Status::Ok();
}

void Client::Connect() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
  }
  resolver_->async_resolve(
      options_.host, std::to_string(options_.port),
      [this](const boost::system::error_code& ec, asio::ip::tcp::resolver::results_type results) {
        if (ec) return ScheduleReconnect("cannot resolve " + options_.host + ": " + ec.message());
        // Each connection gets its own strand.
        auto socket = std::make_shared<asio::ip::tcp::socket>(asio::make_strand(io_->context()));
        connecting_ = socket;
        asio::async_connect(*socket, results,
                            asio::bind_executor(retry_timer_->get_executor(),
                                                [this, socket](const boost::system::error_code& e,
                                                               const asio::ip::tcp::endpoint&) {
                                                  OnConnected(e, socket);
                                                }));
      });
}

void Client::OnConnected(const boost::system::error_code& ec,
                         std::shared_ptr<asio::ip::tcp::socket> socket) {
  connecting_.reset();
  if (ec) {
    return ScheduleReconnect("cannot connect to " + options_.host + ":" +
                             std::to_string(options_.port) + ": " + ec.message());
  }
  auto connection = std::make_shared<Connection>(
      MakeStream(std::move(*socket), options_.connection.tls, StreamSide::kConnected,
                 options_.host),
      options_.connection, options_.node_id, queue_, stats_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    connection_ = connection;
  }
  connection->Start([this](const Connection::Ptr& c, Envelope e) { OnEnvelope(c, std::move(e)); },
                    [this](const Connection::Ptr& c, const Status& s) { OnClosed(c, s); });
  Hello hello;
  hello.node_id = options_.node_id;
  hello.role = options_.role;
  hello.protocol_version = options_.protocol_version;
  hello.listen_address = options_.listen_address;
  hello.software = "dslam";
  if (!options_.connection.auth_key.empty()) {
    hello.auth_nonce = RandomNonce();
    std::lock_guard<std::mutex> lock(mutex_);
    client_nonce_ = hello.auth_nonce;
    server_nonce_.clear();
  }
  connection->SendDirect(hello);
}

void Client::OnEnvelope(const Connection::Ptr& connection, Envelope envelope) {
  bool handshaken;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handshaken = connected_ && connection_ == connection;
  }
  if (!handshaken) return OnHandshakeMessage(connection, std::move(envelope));
  if (IsControlProtocol(envelope.payload) && !std::holds_alternative<Ack>(envelope.payload)) {
    connection->Close(Status::Error("handshake message after the handshake"));
    return;
  }
  if (const auto* ack = std::get_if<Ack>(&envelope.payload); ack && outbox_) {
    const size_t removed = outbox_->Ack(ack->sequence);
    DSLAM_VLOG(2, kModule) << "ack #" << ack->sequence << ": " << removed << " delivered, "
                           << outbox_->size() << " unacknowledged";
  }
  if (callbacks_.on_message) callbacks_.on_message(std::move(envelope));
}

// A configuration mismatch that retrying cannot fix: stop reconnecting.
void Client::Fail(const Connection::Ptr& connection, const std::string& why) {
  DSLAM_LOG(ERROR, kModule) << "node " << options_.node_id << ": " << why << "; not retrying";
  {
    std::lock_guard<std::mutex> lock(mutex_);
    failed_ = true;
  }
  connection->Close(Status::Error(why));
}

void Client::OnHandshakeMessage(const Connection::Ptr& connection, Envelope envelope) {
  const std::string& key = options_.connection.auth_key;
  if (auto* refuse = std::get_if<HelloRefuse>(&envelope.payload)) {
    const bool permanent = IsPermanent(refuse->reason);
    DSLAM_LOG(ERROR, kModule) << "node " << options_.node_id << " refused by " << options_.host
                              << ":" << options_.port << ": " << RefuseReasonName(refuse->reason)
                              << " (" << refuse->detail << ")"
                              << (permanent ? "; not retrying" : "; will retry");
    if (permanent) {
      std::lock_guard<std::mutex> lock(mutex_);
      failed_ = true;
    }
    if (callbacks_.on_refused) callbacks_.on_refused(*refuse);
    connection->Close(Status::Error(std::string("refused: ") + RefuseReasonName(refuse->reason)));
    return;
  }
  if (auto* challenge = std::get_if<AuthChallenge>(&envelope.payload)) {
    if (key.empty())
      return Fail(connection, "the server requires a shared key (--key-file) and this node has none");
    std::string client_nonce;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!server_nonce_.empty()) {
        connection->Close(Status::Error("second auth_challenge"));
        return;
      }
      server_nonce_ = challenge->nonce;
      client_nonce = client_nonce_;
    }
    connection->SendDirect(AuthResponse{
        ClientMac(key, options_.node_id, options_.role, client_nonce, challenge->nonce)});
    return;
  }
  auto* ack = std::get_if<HelloAck>(&envelope.payload);
  if (!ack) {
    connection->Close(Status::Error(std::string("expected hello_ack, got ") +
                                    MessageName(envelope.payload)));
    return;
  }
  if (ack->protocol_version != kProtocolVersion) {
    connection->Close(Status::Error("hello_ack with protocol version " +
                                    std::to_string(ack->protocol_version)));
    return;
  }
  if (!key.empty()) {
    std::string client_nonce, server_nonce;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      client_nonce = client_nonce_;
      server_nonce = server_nonce_;
    }
    if (server_nonce.empty())
      return Fail(connection, "the server accepted without authenticating (it has no key)");
    const std::string expected =
        ServerProof(key, ack->node_id, options_.node_id, client_nonce, server_nonce);
    if (!MacEqual(expected, ack->auth_proof))
      return Fail(connection, "the server's proof of the shared key is wrong");
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (connection_ != connection || stopping_) return;
    connected_ = true;
    backoff_ = options_.initial_backoff;
    peer_acks_ = ack->acknowledges;
  }
  DSLAM_LOG(INFO, kModule) << "connected to " << NodeRoleName(ack->role) << " node "
                           << ack->node_id << " at " << connection->remote()
                           << " (" << (key.empty() ? "unauthenticated" : "authenticated") << ", "
                           << connection->transport() << ")";
  if (outbox_ && !ack->acknowledges) {
    std::lock_guard<std::mutex> order(outbox_->order_mutex());
    outbox_->Ack(UINT64_MAX);  // a peer without acks: the queue alone, as without an outbox
  } else if (outbox_) {
    // Nothing leaves before EnableQueue: re-queue the unacknowledged backlog, oldest first.
    std::lock_guard<std::mutex> order(outbox_->order_mutex());
    auto backlog = outbox_->Backlog();
    if (!backlog.empty()) {
      DSLAM_LOG(INFO, kModule) << "sending " << backlog.size() << " unacknowledged messages ("
                               << outbox_->bytes() << " bytes) again";
    }
    queue_->ReplaceBulk(std::move(backlog));
  }
  connection->EnableQueue(ack->node_id);
  if (callbacks_.on_connected) callbacks_.on_connected(*ack);
}

void Client::OnClosed(const Connection::Ptr& connection, const Status& reason) {
  bool was_connected = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (connection_ != connection) return;
    was_connected = connected_;
    connected_ = false;
    connection_.reset();
  }
  if (was_connected && callbacks_.on_disconnected) callbacks_.on_disconnected(reason);
  asio::post(retry_timer_->get_executor(),
             [this, why = reason.message()] { ScheduleReconnect(why); });
}

// Runs on the client strand.
void Client::ScheduleReconnect(const std::string& why) {
  std::chrono::milliseconds delay;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ || failed_) return;
    delay = backoff_;
    backoff_ = std::min(options_.max_backoff, backoff_ * 2);
  }
  DSLAM_LOG(INFO, kModule) << "link to " << options_.host << ":" << options_.port
                           << " down (" << why << "); retrying in " << delay.count() << " ms";
  retry_timer_->expires_after(delay);
  retry_timer_->async_wait([this](const boost::system::error_code& ec) {
    if (!ec) Connect();
  });
}

Status Client::Send(const Message& message, Priority priority, uint64_t coalesce_key,
                    size_t* queued_bytes) {
  if (!queue_) return Status::Error("client not started");
  const uint64_t sequence = queue_->NextSequence();
  auto bytes = Encode(Envelope{kProtocolVersion, sequence, options_.node_id, message},
                      options_.connection.codec);
  if (!bytes.ok()) return bytes.status();
  const size_t size = bytes->size();
  OutgoingMessage outgoing{std::move(bytes).value(), priority, sequence, MessageName(message),
                           coalesce_key};
  std::unique_lock<std::mutex> order;
  bool peer_acks;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    peer_acks = peer_acks_;
  }
  if (outbox_ && peer_acks && priority == Priority::kBulk) {
    order = std::unique_lock<std::mutex>(outbox_->order_mutex());
    if (!outbox_->Add(outgoing)) {
      stats_->bulk_dropped++;
      return Status::Error(std::string(MessageName(message)) + " not sent: outbox full (" +
                           std::to_string(outbox_->size()) + " messages, " +
                           std::to_string(outbox_->bytes()) + " bytes unacknowledged)");
    }
  }
  const auto result = queue_->Push(std::move(outgoing));
  if (order.owns_lock()) order.unlock();
  if (result == SendQueue::PushResult::kFull || result == SendQueue::PushResult::kClosed) {
    if (priority == Priority::kBulk) stats_->bulk_dropped++;
    return Status::Error(std::string(MessageName(message)) + " not sent: " +
                         PushResultName(result));
  }
  Connection::Ptr connection;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    connection = connection_;
  }
  if (connection) connection->Notify();
  if (queued_bytes) *queued_bytes = size;
  return Status::Ok();
}

void Client::Disconnect(const std::string& why) {
  Connection::Ptr connection;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    connection = connection_;
  }
  if (connection) connection->Close(Status::Error(why));
}

bool Client::connected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return connected_;
}

bool Client::failed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failed_;
}

void Client::Stop() {
  if (!io_) return;
  Connection::Ptr connection;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    connection = connection_;
  }
  asio::post(retry_timer_->get_executor(), [this] {
    retry_timer_->cancel();
    resolver_->cancel();
    boost::system::error_code ignored;
    if (connecting_) connecting_->close(ignored);
  });
  if (connection) connection->Close(Status::Error("client stopping"));
  queue_->Close();
  io_->Stop();
  std::lock_guard<std::mutex> lock(mutex_);
  connection_.reset();
  connected_ = false;
}

}  // namespace dslam::common
