// Accepts connections and runs the server side of the handshake: the first message must be
// a Hello with our protocol version, a valid node id that is not already connected, and an
// accepted role; with a shared key (ConnectionOptions::auth_key) the peer must then answer
// an AuthChallenge with the right HMAC. Otherwise a HelloRefuse says why and the connection
// is closed. Nothing a connection sends before it is accepted reaches the callbacks. With
// ConnectionOptions::tls every accepted connection first runs the TLS handshake as the
// server (presenting the certificate; with a CA, requiring the client's).
// Callbacks run on io threads and must not block (push to a queue).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/net/connection.h"
#include "common/net/io_threads.h"

namespace dslam::common {

struct ServerOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;  // 0: ephemeral, see Server::port()
  uint32_t node_id = 0;
  NodeRole role = NodeRole::kMnode;
  std::vector<NodeRole> accepted_roles;  // empty: any role
  int io_threads = 1;
  // Announced in HelloAck: the owner calls SendAck for every data message it has taken
  // care of, so reliable clients keep and resend unacknowledged messages.
  bool acknowledges = false;
  ConnectionOptions connection;
};

struct PeerInfo {
  uint32_t node_id = 0;
  NodeRole role = NodeRole::kUnspecified;
  std::string listen_address;  // the peer's merge listener, from its Hello
  std::string remote;          // ip:port of the socket
  uint64_t session = 0;        // distinct for every accepted connection
};

// Counters of one handshaken connection (they restart with every new session).
struct PeerTraffic {
  uint32_t node_id = 0;
  uint64_t session = 0;
  uint64_t bytes_received = 0, messages_received = 0;
  uint64_t bytes_sent = 0, messages_sent = 0;
};

struct ServerCallbacks {
  std::function<void(const PeerInfo&)> on_connected;
  // Data messages and Acks of a handshaken peer.
  std::function<void(const PeerInfo&, Envelope)> on_message;
  std::function<void(const PeerInfo&, const Status& reason)> on_disconnected;
};

class Server {
 public:
  Server() = default;
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds, listens and starts the io threads.
  Status Start(const ServerOptions& options, ServerCallbacks callbacks);
  uint16_t port() const { return port_; }

  // Encodes on the calling thread and queues for `node`. Errors: not connected, encoding
  // failed, queue full (bulk is dropped; control only when 100k commands are pending). When
  // queued and `queued_bytes` is set, it gets the encoded envelope's size (as Client::Send).
  Status Send(uint32_t node, const Message& message, Priority priority,
              uint64_t coalesce_key = 0, size_t* queued_bytes = nullptr);
  // Cumulative Ack of everything up to `sequence`, sent only if `session` is still the
  // node's live connection (sequence numbers belong to one connection's sender).
  Status SendAck(uint32_t node, uint64_t session, uint64_t sequence);
  // Closes the node's connection (e.g. overload: the peer resends its backlog).
  void Disconnect(uint32_t node, const std::string& why);
  std::vector<PeerInfo> Peers() const;
  std::vector<PeerTraffic> Traffic() const;
  // Closes every connection and joins the io threads. Idempotent.
  void Stop();

 private:
  struct Peer {
    Connection::Ptr connection;
    PeerInfo info;
  };
  void DoAccept();
  void OnAccepted(const boost::system::error_code& ec, boost::asio::ip::tcp::socket socket);
  void OnEnvelope(const Connection::Ptr& connection, Envelope envelope);
  struct PendingAuth {
    Hello hello;
    std::string server_nonce;
  };
  void OnHello(const Connection::Ptr& connection, const Hello& hello);
  void OnAuthResponse(const Connection::Ptr& connection, const AuthResponse& response);
  void Accept(const Connection::Ptr& connection, const Hello& hello, std::string proof);
  void Refuse(const Connection::Ptr& connection, uint32_t node, RefuseReason reason,
              const std::string& detail);
  void OnClosed(const Connection::Ptr& connection, const Status& reason);

  ServerOptions options_;
  ServerCallbacks callbacks_;
  std::unique_ptr<IoThreads> io_;
  std::unique_ptr<boost::asio::ip::tcp::acceptor> acceptor_;
  std::unique_ptr<boost::asio::steady_timer> accept_retry_;
  uint16_t port_ = 0;

  mutable std::mutex mutex_;
  std::set<Connection::Ptr> pending_;  // guarded by mutex_: not yet handshaken
  std::map<uint32_t, Peer> peers_;     // guarded by mutex_
  std::map<Connection::Ptr, PendingAuth> challenged_;  // guarded by mutex_
  uint64_t next_session_ = 0;          // guarded by mutex_
  bool stopping_ = false;              // guarded by mutex_
};

}  // namespace dslam::common
