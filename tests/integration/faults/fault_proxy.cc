#include "fault_proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace dslam::common::testing {

struct FaultProxy::Pair {
  int client = -1, server = -1;
  size_t cut_after = SIZE_MAX;  // client->server bytes
  size_t forwarded = 0;
  bool cut_done = false;  // the scheduled cut happened (upstream pump only)
  std::atomic<bool> cut{false};
  void Cut() {
    if (cut.exchange(true)) return;
    shutdown(client, SHUT_RDWR);
    shutdown(server, SHUT_RDWR);
  }
};

FaultProxy::FaultProxy(uint16_t upstream_port) : upstream_port_(upstream_port) {
  listen_fd_ = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  listen(listen_fd_, 16);
  socklen_t len = sizeof(addr);
  getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  acceptor_ = std::thread([this] { AcceptLoop(); });
}

FaultProxy::~FaultProxy() {
  stopping_ = true;
  acceptor_.join();
  close(listen_fd_);
  CutAll();
  std::vector<std::thread> pumps;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pumps.swap(pumps_);
  }
  for (auto& t : pumps) t.join();
  for (auto& p : pairs_) {
    close(p->client);
    close(p->server);
  }
}

void FaultProxy::CutAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& p : pairs_)
    if (!p->cut) {
      p->Cut();
      cuts_++;
    }
}

void FaultProxy::AcceptLoop() {
  while (!stopping_) {
    pollfd pfd{listen_fd_, POLLIN, 0};
    if (poll(&pfd, 1, 20) <= 0) continue;
    const int client = accept(listen_fd_, nullptr, nullptr);
    if (client < 0) continue;
    const int server = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = htons(upstream_port_);
    if (connect(server, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      close(client);
      close(server);
      continue;
    }
    auto pair = std::make_shared<Pair>();
    pair->client = client;
    pair->server = server;
    accepted_++;
    std::lock_guard<std::mutex> lock(mutex_);
    if (!cut_schedule_.empty()) {
      pair->cut_after = cut_schedule_.front();
      cut_schedule_.pop_front();
    }
    pairs_.push_back(pair);
    pumps_.emplace_back([this, pair] { Pump(pair, true); });
    pumps_.emplace_back([this, pair] { Pump(pair, false); });
  }
}

// upstream: client -> server (where the cut schedule applies).
void FaultProxy::Pump(std::shared_ptr<Pair> pair, bool upstream) {
  const int from = upstream ? pair->client : pair->server;
  const int to = upstream ? pair->server : pair->client;
  char buffer[16384];
  while (!pair->cut) {
    const ssize_t n = read(from, buffer, sizeof(buffer));
    if (n <= 0) break;
    size_t allowed = static_cast<size_t>(n);
    if (upstream && pair->cut_after != SIZE_MAX)
      allowed = std::min(allowed, pair->cut_after - pair->forwarded);
    if (delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_.load()));
    if (const size_t limit = record_limit_.load(); limit > 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      std::string& copy = recorded_[upstream ? 0 : 1];
      if (copy.size() < limit) copy.append(buffer, std::min(allowed, limit - copy.size()));
    }
    size_t sent = 0;
    while (sent < allowed) {
      const ssize_t w = send(to, buffer + sent, allowed - sent, MSG_NOSIGNAL);
      if (w <= 0) break;
      sent += static_cast<size_t>(w);
    }
    if (upstream) pair->forwarded += sent;
    if (upstream && pair->forwarded >= pair->cut_after) {
      cuts_++;
      pair->cut_done = true;
      break;
    }
    if (sent < allowed) break;
  }
  if (upstream && pair->cut_after != SIZE_MAX && !pair->cut_done) {
    // Closed before its cut (e.g. refused at the handshake): the next connection gets it.
    std::lock_guard<std::mutex> lock(mutex_);
    cut_schedule_.push_front(pair->cut_after);
  }
  pair->Cut();
}

}  // namespace dslam::common::testing
