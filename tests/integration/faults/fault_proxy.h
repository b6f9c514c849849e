// A TCP proxy for fault tests (thread based, 127.0.0.1, ephemeral port): forwards every
// accepted connection to `upstream_port` and can, on a schedule, cut a connection after a
// number of client->server bytes (mid-frame), cut everything now, or delay each chunk. It
// can also keep a copy of what it forwards (what an eavesdropper on the link would see).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace dslam::common::testing {

class FaultProxy {
 public:
  explicit FaultProxy(uint16_t upstream_port);
  ~FaultProxy();
  uint16_t port() const { return port_; }
  // The n-th accepted connection (0-based, in order of the calls) is cut after it forwarded
  // `bytes` client->server bytes. A connection that closes before that (say, refused at the
  // handshake) hands its cut on to the next one.
  void CutConnectionAfter(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    cut_schedule_.push_back(bytes);
  }
  void SetDelay(std::chrono::milliseconds delay) { delay_ms_ = static_cast<int>(delay.count()); }
  void CutAll();
  // Keeps the first `max_bytes` forwarded in each direction (connections in the order
  // their chunks pass).
  void Record(size_t max_bytes) { record_limit_ = max_bytes; }
  std::string Recorded(bool client_to_server) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return recorded_[client_to_server ? 0 : 1];
  }
  int connections() const { return accepted_.load(); }
  int cuts() const { return cuts_.load(); }

 private:
  struct Pair;
  void AcceptLoop();
  void Pump(std::shared_ptr<Pair> pair, bool upstream);

  const uint16_t upstream_port_;
  int listen_fd_ = -1;
  uint16_t port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<int> accepted_{0}, cuts_{0}, delay_ms_{0};
  std::atomic<size_t> record_limit_{0};
  std::thread acceptor_;
  mutable std::mutex mutex_;
  std::string recorded_[2];                   // guarded by mutex_: up, down
  std::deque<size_t> cut_schedule_;           // guarded by mutex_
  std::vector<std::shared_ptr<Pair>> pairs_;  // guarded by mutex_
  std::vector<std::thread> pumps_;            // guarded by mutex_
};

}  // namespace dslam::common::testing
