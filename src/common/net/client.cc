#include "common/net/client.h"

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>

#include "common/core/logging.h"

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
  options_ = options;
  callbacks_ = std::move(callbacks);
  backoff_ = options.initial_backoff;
  queue_ = std::make_shared<SendQueue>(options.connection.queue);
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
  auto connection = std::make_shared<Connection>(std::move(*socket), options_.connection,
                                                 options_.node_id, queue_, stats_);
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
  connection->SendDirect(hello);
}

void Client::OnEnvelope(const Connection::Ptr& connection, Envelope envelope) {
  bool handshaken;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handshaken = connected_ && connection_ == connection;
  }
  if (handshaken) {
    if (std::holds_alternative<Hello>(envelope.payload) ||
        std::holds_alternative<HelloAck>(envelope.payload) ||
        std::holds_alternative<HelloRefuse>(envelope.payload)) {
      connection->Close(Status::Error("handshake message after the handshake"));
      return;
    }
    if (callbacks_.on_message) callbacks_.on_message(std::move(envelope));
    return;
  }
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
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (connection_ != connection || stopping_) return;
    connected_ = true;
    backoff_ = options_.initial_backoff;
  }
  DSLAM_LOG(INFO, kModule) << "connected to " << NodeRoleName(ack->role) << " node "
                           << ack->node_id << " at " << connection->remote();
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

Status Client::Send(const Message& message, Priority priority, uint64_t coalesce_key) {
  if (!queue_) return Status::Error("client not started");
  const uint64_t sequence = queue_->NextSequence();
  auto bytes = Encode(Envelope{kProtocolVersion, sequence, options_.node_id, message},
                      options_.connection.codec);
  if (!bytes.ok()) return bytes.status();
  const auto result = queue_->Push(
      {std::move(bytes).value(), priority, sequence, MessageName(message), coalesce_key});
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
  return Status::Ok();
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
