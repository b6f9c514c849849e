// Outgoing messages of one link, in two priorities: control (commands, acks) always leaves
// before bulk (keyframes, pose graphs, maps). Thread-safe: producers are app threads, the
// consumer is the connection's strand. Never blocks. Messages are already encoded.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace dslam::common {

enum class Priority : uint8_t { kControl = 0, kBulk = 1 };

struct OutgoingMessage {
  std::string envelope;  // serialized Envelope (not yet framed)
  Priority priority = Priority::kBulk;
  uint64_t sequence = 0;
  const char* name = "";   // message name for logs
  // Non-zero: a queued bulk message with the same key is replaced (e.g. newest pose graph).
  uint64_t coalesce_key = 0;
};

struct SendQueueOptions {
  size_t max_control_messages = 100000;  // commands are small and never dropped silently
  size_t max_bulk_messages = 64;
  size_t max_bulk_bytes = size_t{512} << 20;
};

class SendQueue {
 public:
  enum class PushResult { kQueued, kReplaced, kFull, kClosed };

  explicit SendQueue(SendQueueOptions options = {});

  PushResult Push(OutgoingMessage message);
  std::optional<OutgoingMessage> PopControl();
  std::optional<OutgoingMessage> PopBulk();
  // Replaces the queued bulk messages with `messages` (a reliable link's unacknowledged
  // backlog after a reconnect), ignoring the bulk bounds: the outbox bounds them.
  void ReplaceBulk(std::vector<OutgoingMessage> messages);
  // Drops everything and refuses new messages.
  void Close();

  uint64_t NextSequence() { return ++sequence_; }
  size_t control_size() const;
  size_t bulk_size() const;
  size_t bulk_bytes() const;

 private:
  const SendQueueOptions options_;
  std::atomic<uint64_t> sequence_{0};
  mutable std::mutex mutex_;
  std::deque<OutgoingMessage> control_;  // guarded by mutex_
  std::deque<OutgoingMessage> bulk_;     // guarded by mutex_
  size_t bulk_bytes_ = 0;                // guarded by mutex_
  bool closed_ = false;                  // guarded by mutex_
};

const char* PushResultName(SendQueue::PushResult result);

}  // namespace dslam::common
