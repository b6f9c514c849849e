// Connecting side of a link: connects, sends Hello, waits for HelloAck, and reconnects with
// exponential backoff whenever the link drops (stops retrying on a permanent refusal such as
// a protocol version mismatch). Messages are queued in one SendQueue that survives
// reconnects: Send() never blocks and works while disconnected (messages leave once the
// link is up). Without `reliable`, a message that was being written when the link died is
// lost; with it, bulk messages stay in a sequenced Outbox until the peer's cumulative Ack
// covers them and the unacknowledged backlog is sent again after every reconnect (only with
// a peer whose HelloAck says it acknowledges; with another peer, the outbox is not used).
// With ConnectionOptions::auth_key the handshake answers the server's challenge and checks
// the server's proof; a server that does not prove the key is left (no data is sent). With
// ConnectionOptions::tls every connection first runs the TLS handshake as the client (the
// server's certificate is checked against the CA, and with TlsContext::verify_host against
// `host`); a failed TLS handshake is retried like a dropped link.
// Callbacks run on io threads and must not block (push to a queue).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/net/connection.h"
#include "common/net/io_threads.h"
#include "common/net/outbox.h"

namespace dslam::common {

struct ClientOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  uint32_t node_id = 0;
  NodeRole role = NodeRole::kEnode;
  std::string listen_address;  // sent in Hello: where peers reach our merge listener
  std::chrono::milliseconds initial_backoff{100};
  std::chrono::milliseconds max_backoff{5000};
  uint32_t protocol_version = kProtocolVersion;  // only tests change this
  bool reliable = false;  // keep bulk messages until acknowledged, resend after reconnects
  OutboxOptions outbox;
  ConnectionOptions connection;
};

struct ClientCallbacks {
  std::function<void(const HelloAck&)> on_connected;
  std::function<void(Envelope)> on_message;  // data messages and Acks
  std::function<void(const Status& reason)> on_disconnected;
  std::function<void(const HelloRefuse&)> on_refused;
};

class Client {
 public:
  Client() = default;
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  Status Start(const ClientOptions& options, ClientCallbacks callbacks);
  // Encodes on the calling thread and queues. Errors: encoding failed, queue full
  // (LinkStats::bulk_dropped counts dropped bulk messages), stopped. When queued and
  // `queued_bytes` is set, it gets the encoded envelope's size (what the message costs on
  // the wire before framing): callers count bytes without encoding again.
  Status Send(const Message& message, Priority priority, uint64_t coalesce_key = 0,
              size_t* queued_bytes = nullptr);
  bool connected() const;
  // True after a permanent refusal: the client no longer reconnects.
  bool failed() const;
  const LinkStats& stats() const { return *stats_; }
  // Reliable clients: messages sent but not yet acknowledged, and their encoded bytes.
  size_t unacked_messages() const { return outbox_ ? outbox_->size() : 0; }
  size_t unacked_bytes() const { return outbox_ ? outbox_->bytes() : 0; }
  // Closes the current connection, if any, with `why` in the log line; the client connects
  // again after its backoff, as after any drop (e.g. the owner cannot take what it sends).
  void Disconnect(const std::string& why);
  // Closes the link and joins the io thread. Idempotent.
  void Stop();

 private:
  void Connect();
  void OnConnected(const boost::system::error_code& ec,
                   std::shared_ptr<boost::asio::ip::tcp::socket> socket);
  void OnEnvelope(const Connection::Ptr& connection, Envelope envelope);
  void OnClosed(const Connection::Ptr& connection, const Status& reason);
  void ScheduleReconnect(const std::string& why);
  void OnHandshakeMessage(const Connection::Ptr& connection, Envelope envelope);
  void Fail(const Connection::Ptr& connection, const std::string& why);

  ClientOptions options_;
  ClientCallbacks callbacks_;
  std::unique_ptr<IoThreads> io_;
  std::unique_ptr<boost::asio::ip::tcp::resolver> resolver_;  // used on the client strand only
  std::unique_ptr<boost::asio::steady_timer> retry_timer_;    // used on the client strand only
  std::shared_ptr<boost::asio::ip::tcp::socket> connecting_;  // used on the client strand only
  std::shared_ptr<SendQueue> queue_;
  std::unique_ptr<Outbox> outbox_;  // reliable clients only
  std::shared_ptr<LinkStats> stats_ = std::make_shared<LinkStats>();

  mutable std::mutex mutex_;
  Connection::Ptr connection_;                  // guarded by mutex_
  bool connected_ = false;                      // guarded by mutex_
  bool failed_ = false;                         // guarded by mutex_
  bool stopping_ = false;                       // guarded by mutex_
  std::chrono::milliseconds backoff_{0};        // guarded by mutex_
  std::string client_nonce_, server_nonce_;     // guarded by mutex_: current handshake
  bool peer_acks_ = true;  // guarded by mutex_: last HelloAck said the peer sends Acks
};

}  // namespace dslam::common
