// Helpers for the network integration tests: a thread-safe inbox with bounded waits and a
// raw blocking TCP peer that can send arbitrary bytes (garbage, forged frames).
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include "common/net/fragment_assembler.h"
#include "common/net/frame.h"
#include "common/wire/codec.h"

namespace dslam::common::testing {

inline constexpr auto kWait = std::chrono::seconds(10);

// Polls a condition that no inbox signals, every 5 ms, until it holds (true) or `timeout`
// passes (false).
inline bool Eventually(const std::function<bool()>& condition,
                       std::chrono::milliseconds timeout = kWait) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// Collects values from io threads; tests wait on conditions, never sleep.
template <typename T>
class Inbox {
 public:
  void Add(T value) {
    std::lock_guard<std::mutex> lock(mutex_);
    items_.push_back(std::move(value));
    changed_.notify_all();
  }
  // Waits until pred(items) holds or the timeout passes; returns pred's last value.
  bool WaitUntil(const std::function<bool(const std::vector<T>&)>& pred,
                 std::chrono::milliseconds timeout = kWait) {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return pred(items_); });
  }
  bool WaitForCount(size_t n, std::chrono::milliseconds timeout = kWait) {
    return WaitUntil([n](const std::vector<T>& v) { return v.size() >= n; }, timeout);
  }
  std::vector<T> Items() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<T> items_;
};

// A blocking TCP peer for tests. Reads time out after `read_timeout`.
class RawPeer {
 public:
  explicit RawPeer(uint16_t port, std::chrono::milliseconds read_timeout = kWait);
  bool connected() const { return connected_; }
  bool SendBytes(const std::string& bytes);
  bool SendEnvelope(const Envelope& envelope);
  // Next envelope (fragments reassembled); error on timeout, EOF or bad data.
  Result<Envelope> ReadEnvelope();
  // Sends a Hello and expects a HelloAck.
  bool Handshake(uint32_t node_id);
  // True when the other side closes the connection (EOF or reset) before the timeout,
  // discarding whatever arrives first.
  bool WaitClosed();

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  bool connected_ = false;
  FrameDecoder decoder_;
  FragmentAssembler assembler_{size_t{1} << 30};
  std::vector<std::string> frames_;
  size_t next_frame_ = 0;
  uint64_t sequence_ = 0;
};

}  // namespace dslam::common::testing
