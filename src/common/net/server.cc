#include "common/net/server.h"

#include <algorithm>

#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>

#include "common/core/logging.h"
#include "common/net/auth.h"
#include "common/net/tls.h"

namespace dslam::common {
namespace {
constexpr const char* kModule = "net-server";
namespace asio = boost::asio;
}  // namespace

Server::~Server() { Stop(); }

Status Server::Start(const ServerOptions& options, ServerCallbacks callbacks) {
  CHECK(!io_) << "Server::Start called twice";
  if (options.connection.tls && !options.connection.tls->accepting())
    return Status::Error("TLS context not loaded for accepting connections");
  options_ = options;
  callbacks_ = std::move(callbacks);
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(options.host, ec);
  if (ec) return Status::Error("bad listen address '" + options.host + "': " + ec.message());
  io_ = std::make_unique<IoThreads>(options.io_threads);
  acceptor_ = std::make_unique<asio::ip::tcp::acceptor>(asio::make_strand(io_->context()));
  accept_retry_ = std::make_unique<asio::steady_timer>(acceptor_->get_executor());
  const asio::ip::tcp::endpoint endpoint(address, options.port);
  acceptor_->open(endpoint.protocol(), ec);
  if (!ec) acceptor_->set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_->bind(endpoint, ec);
  if (!ec) acceptor_->listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    acceptor_.reset();
    accept_retry_.reset();
    io_->Stop();
    return Status::Error("cannot listen on " + options.host + ":" +
                         std::to_string(options.port) + ": " + ec.message());
  }
  port_ = acceptor_->local_endpoint().port();
  DSLAM_LOG(INFO, kModule) << "listening on " << options.host << ":" << port_
                           << (options.connection.tls ? " (TLS)" : "");
  asio::post(acceptor_->get_executor(), [this] { DoAccept(); });
  return Status::Ok();
}

void Server::DoAccept() {
  acceptor_->async_accept(asio::make_strand(io_->context()),
                          [this](const boost::system::error_code& ec, asio::ip::tcp::socket s) {
                            OnAccepted(ec, std::move(s));
                          });
}

void Server::OnAccepted(const boost::system::error_code& ec, asio::ip::tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_->is_open()) return;
  if (ec) {  // e.g. out of file descriptors: retry shortly instead of spinning
    DSLAM_LOG(WARNING, kModule) << "accept failed: " << ec.message();
    accept_retry_->expires_after(std::chrono::milliseconds(100));
    accept_retry_->async_wait([this](const boost::system::error_code& e) {
      if (!e) DoAccept();
    });
    return;
  }
  auto connection = std::make_shared<Connection>(
      MakeStream(std::move(socket), options_.connection.tls, StreamSide::kAccepted),
      options_.connection, options_.node_id,
      std::make_shared<SendQueue>(options_.connection.queue), nullptr);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    pending_.insert(connection);
  }
  DSLAM_VLOG(1, kModule) << "accepted " << connection->remote();
  connection->Start([this](const Connection::Ptr& c, Envelope e) { OnEnvelope(c, std::move(e)); },
                    [this](const Connection::Ptr& c, const Status& s) { OnClosed(c, s); });
  DoAccept();
}

void Server::OnEnvelope(const Connection::Ptr& connection, Envelope envelope) {
  std::optional<PeerInfo> info;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = peers_.find(connection->peer_node());
    if (it != peers_.end() && it->second.connection == connection) info = it->second.info;
  }
  const bool handshake = std::holds_alternative<Hello>(envelope.payload) ||
                         std::holds_alternative<HelloAck>(envelope.payload) ||
                         std::holds_alternative<HelloRefuse>(envelope.payload) ||
                         std::holds_alternative<AuthChallenge>(envelope.payload) ||
                         std::holds_alternative<AuthResponse>(envelope.payload);
  if (!info) {  // not accepted yet: only Hello, then (with a key) AuthResponse
    if (auto* hello = std::get_if<Hello>(&envelope.payload)) {
      OnHello(connection, *hello);
    } else if (auto* response = std::get_if<AuthResponse>(&envelope.payload)) {
      OnAuthResponse(connection, *response);
    } else {
      connection->Close(Status::Error(std::string("expected hello, got ") +
                                      MessageName(envelope.payload) +
                                      " before the handshake completed"));
    }
    return;
  }
  if (handshake) {
    connection->Close(Status::Error("handshake message after the handshake"));
    return;
  }
  if (callbacks_.on_message) callbacks_.on_message(*info, std::move(envelope));
}

void Server::Refuse(const Connection::Ptr& connection, uint32_t node, RefuseReason reason,
                    const std::string& detail) {
  DSLAM_LOG(WARNING, kModule) << "refusing " << connection->remote() << " (node " << node
                              << "): " << RefuseReasonName(reason) << ": " << detail;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    challenged_.erase(connection);
  }
  connection->SendDirect(HelloRefuse{reason, detail, kProtocolVersion});
  connection->CloseAfterFlush(Status::Error(std::string("refused: ") + RefuseReasonName(reason)));
}

void Server::OnHello(const Connection::Ptr& connection, const Hello& hello) {
  const uint32_t node = hello.node_id;
  if (hello.protocol_version != kProtocolVersion) {
    return Refuse(connection, node, RefuseReason::kProtocolVersion,
                  "peer speaks version " + std::to_string(hello.protocol_version) +
                      ", this node " + std::to_string(kProtocolVersion));
  }
  if (!IsValidNodeId(node) || node == options_.node_id)
    return Refuse(connection, node, RefuseReason::kInvalidNodeId, "node id " + std::to_string(node));
  const auto& roles = options_.accepted_roles;
  if (!roles.empty() && std::find(roles.begin(), roles.end(), hello.role) == roles.end())
    return Refuse(connection, node, RefuseReason::kRole,
                  std::string("role ") + NodeRoleName(hello.role));
  // Mutual TLS: the certificate names the node it was issued to, and only that node id may
  // be claimed with it (a valid certificate does not make any free id its own).
  const std::string& cn = connection->peer_common_name();
  if (!cn.empty() && cn != NodeCertificateName(node))
    return Refuse(connection, node, RefuseReason::kAuthFailed,
                  "its TLS certificate is issued to '" + cn + "', not to node " + std::to_string(node) +
                  " (a node's certificate must have CN=" + NodeCertificateName(node) + ")");
  const std::string& key = options_.connection.auth_key;
  if (key.empty()) return Accept(connection, hello, "");
  if (hello.auth_nonce.size() != kAuthNonceBytes)
    return Refuse(connection, node, RefuseReason::kAuthFailed,
                  "this node requires a shared key (--key-file); the peer sent no nonce");
  std::string nonce = RandomNonce();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!challenged_.emplace(connection, PendingAuth{hello, nonce}).second) {
      challenged_.erase(connection);
      connection->Close(Status::Error("second hello during the handshake"));
      return;
    }
  }
  connection->SendDirect(AuthChallenge{std::move(nonce)});
}

void Server::OnAuthResponse(const Connection::Ptr& connection, const AuthResponse& response) {
  std::optional<PendingAuth> pending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = challenged_.find(connection);
    if (it != challenged_.end()) {
      pending = std::move(it->second);
      challenged_.erase(it);
    }
  }
  if (!pending) {
    connection->Close(Status::Error("auth_response without a challenge"));
    return;
  }
  const std::string& key = options_.connection.auth_key;
  const Hello& hello = pending->hello;
  const std::string expected =
      ClientMac(key, hello.node_id, hello.role, hello.auth_nonce, pending->server_nonce);
  if (!MacEqual(expected, response.mac)) {
    return Refuse(connection, hello.node_id, RefuseReason::kAuthFailed,
                  "bad HMAC for node " + std::to_string(hello.node_id) +
                      " (wrong key, replayed handshake or spoofed node id)");
  }
  Accept(connection, hello,
         ServerProof(key, options_.node_id, hello.node_id, hello.auth_nonce,
                     pending->server_nonce));
}

void Server::Accept(const Connection::Ptr& connection, const Hello& hello, std::string proof) {
  PeerInfo info{hello.node_id, hello.role, hello.listen_address, connection->remote(), 0};
  std::optional<RefuseReason> refusal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) {
      refusal = RefuseReason::kShuttingDown;
    } else if (peers_.count(hello.node_id)) {
      refusal = RefuseReason::kDuplicateNodeId;
    } else {
      info.session = ++next_session_;
      pending_.erase(connection);
      peers_[hello.node_id] = Peer{connection, info};
    }
  }
  if (refusal == RefuseReason::kShuttingDown)
    return Refuse(connection, hello.node_id, *refusal, "server stopping");
  if (refusal)
    return Refuse(connection, hello.node_id, *refusal,
                  "node " + std::to_string(hello.node_id) + " is already connected");
  DSLAM_LOG(INFO, kModule) << "handshake with node " << hello.node_id << " ("
                           << NodeRoleName(hello.role) << ", " << info.remote << ", listens on '"
                           << hello.listen_address << "'"
                           << (proof.empty() ? ", unauthenticated" : ", authenticated") << ", "
                           << connection->transport() << ")";
  HelloAck ack;
  ack.node_id = options_.node_id;
  ack.role = options_.role;
  ack.heartbeat_interval_ms = static_cast<uint32_t>(options_.connection.heartbeat_interval.count());
  ack.auth_proof = std::move(proof);
  ack.acknowledges = options_.acknowledges;
  connection->SendDirect(std::move(ack));
  connection->EnableQueue(hello.node_id);
  if (callbacks_.on_connected) callbacks_.on_connected(info);
}

void Server::OnClosed(const Connection::Ptr& connection, const Status& reason) {
  std::optional<PeerInfo> info;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_.erase(connection);
    challenged_.erase(connection);
    auto it = peers_.find(connection->peer_node());
    if (it != peers_.end() && it->second.connection == connection) {
      info = it->second.info;
      peers_.erase(it);
    }
  }
  connection->queue()->Close();
  if (info && callbacks_.on_disconnected) callbacks_.on_disconnected(*info, reason);
}

Status Server::Send(uint32_t node, const Message& message, Priority priority,
                    uint64_t coalesce_key, size_t* queued_bytes) {
  Connection::Ptr connection;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = peers_.find(node);
    if (it == peers_.end())
      return Status::Error("node " + std::to_string(node) + " is not connected");
    connection = it->second.connection;
  }
  const uint64_t sequence = connection->queue()->NextSequence();
  auto bytes = Encode(Envelope{kProtocolVersion, sequence, options_.node_id, message},
                      options_.connection.codec);
  if (!bytes.ok()) return bytes.status();
  const size_t size = bytes->size();
  const auto result = connection->queue()->Push(
      {std::move(bytes).value(), priority, sequence, MessageName(message), coalesce_key});
  if (result == SendQueue::PushResult::kFull || result == SendQueue::PushResult::kClosed) {
    return Status::Error(std::string("not sent to node ") + std::to_string(node) + ": " +
                         MessageName(message) + " " + PushResultName(result));
  }
  connection->Notify();
  if (queued_bytes) *queued_bytes = size;
  return Status::Ok();
}

Status Server::SendAck(uint32_t node, uint64_t session, uint64_t sequence) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = peers_.find(node);
    if (it == peers_.end() || it->second.info.session != session)
      return Status::Error("ack for an old connection of node " + std::to_string(node));
  }
  return Send(node, Ack{sequence}, Priority::kControl);
}

void Server::Disconnect(uint32_t node, const std::string& why) {
  Connection::Ptr connection;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = peers_.find(node);
    if (it == peers_.end()) return;
    connection = it->second.connection;
  }
  connection->Close(Status::Error(why));
}

std::vector<PeerInfo> Server::Peers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<PeerInfo> out;
  for (const auto& [id, peer] : peers_) out.push_back(peer.info);
  return out;
}

std::vector<PeerTraffic> Server::Traffic() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<PeerTraffic> out;
  for (const auto& [id, peer] : peers_) {
    const LinkStats& s = peer.connection->stats();
    out.push_back({id, peer.info.session, s.bytes_received.load(), s.messages_received.load(),
                   s.bytes_sent.load(), s.messages_sent.load()});
  }
  return out;
}

void Server::Stop() {
  if (!io_) return;
  std::vector<Connection::Ptr> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    all.assign(pending_.begin(), pending_.end());
    for (const auto& [id, peer] : peers_) all.push_back(peer.connection);
  }
  if (acceptor_) {
    asio::post(acceptor_->get_executor(), [this] {
      boost::system::error_code ignored;
      acceptor_->close(ignored);
      accept_retry_->cancel();
    });
  }
  for (const auto& c : all) c->Close(Status::Error("server stopping"));
  io_->Stop();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_.clear();
    challenged_.clear();
    peers_.clear();
  }
  DSLAM_LOG(INFO, kModule) << "stopped (port " << port_ << ")";
}

}  // namespace dslam::common

