// Sequenced outbox of a reliable link (docs/protocol.md, "Delivery"): every message the
// peer must receive stays here, encoded, from Send until the peer's cumulative Ack covers
// its sequence number; after a reconnect the whole backlog is sent again, oldest first.
// Bounded by messages and bytes: a message that does not fit is refused (the caller logs
// and counts it). A message with a coalesce key replaces an unacknowledged one with the same
// key (newest pose graph). Thread-safe.
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <vector>

#include "common/net/send_queue.h"

namespace dslam::common {

struct OutboxOptions {
  size_t max_messages = 1024;
  size_t max_bytes = size_t{256} << 20;
};

class Outbox {
 public:
  explicit Outbox(OutboxOptions options = {}) : options_(options) {}

  // False when the message does not fit (nothing changes).
  bool Add(const OutgoingMessage& message);
  // Drops every message with sequence <= `sequence`; returns how many.
  size_t Ack(uint64_t sequence);
  // Copy of the backlog, oldest first.
  std::vector<OutgoingMessage> Backlog() const;

  size_t size() const;
  size_t bytes() const;
  uint64_t acked_sequence() const;
  // Held while a message is added to the outbox and to the send queue, and while the
  // backlog is re-queued, so that the two stay in the same order.
  std::mutex& order_mutex() { return order_mutex_; }

 private:
  const OutboxOptions options_;
  std::mutex order_mutex_;
  mutable std::mutex mutex_;
  std::deque<OutgoingMessage> pending_;  // guarded by mutex_, by sequence
  size_t bytes_ = 0;                     // guarded by mutex_
  uint64_t acked_ = 0;                   // guarded by mutex_
};

}  // namespace dslam::common
