// A TCP proxy for fault tests (thread based, 127.0.0.1, ephemeral port): forwards every
// accepted connection to `upstream_port` and can, on a schedule, cut a connection after a
// number of client->server bytes (mid-frame), cut everything now, or delay each chunk.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace dslam::common::testing {

class FaultProxy {
 public:
  explicit FaultProxy(uint16_t upstream_port);
  ~FaultProxy();
  uint16_t port() const { return port_; }
  // The n-th accepted connection (0-based, in order of the calls) is cut after it forwarded
  // `bytes` client->server bytes.
  void CutConnectionAfter(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    cut_schedule_.push_back(bytes);
  }
  void SetDelay(std::chrono::milliseconds delay) { delay_ms_ = static_cast<int>(delay.count()); }
  void CutAll();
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
  std::thread acceptor_;
  std::mutex mutex_;
  std::deque<size_t> cut_schedule_;           // guarded by mutex_
  std::vector<std::shared_ptr<Pair>> pairs_;  // guarded by mutex_
  std::vector<std::thread> pumps_;            // guarded by mutex_
};

}  // namespace dslam::common::testing
