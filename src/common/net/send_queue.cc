#include "common/net/send_queue.h"

namespace dslam::common {

SendQueue::SendQueue(SendQueueOptions options) : options_(options) {}

SendQueue::PushResult SendQueue::Push(OutgoingMessage message) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return PushResult::kClosed;
  if (message.priority == Priority::kControl) {
    if (control_.size() >= options_.max_control_messages) return PushResult::kFull;
    control_.push_back(std::move(message));
    return PushResult::kQueued;
  }
  if (message.coalesce_key != 0) {
    for (OutgoingMessage& queued : bulk_) {
      if (queued.coalesce_key != message.coalesce_key) continue;
      bulk_bytes_ = bulk_bytes_ - queued.envelope.size() + message.envelope.size();
      queued = std::move(message);
      return PushResult::kReplaced;
    }
  }
  if (bulk_.size() >= options_.max_bulk_messages ||
      bulk_bytes_ + message.envelope.size() > options_.max_bulk_bytes) {
    return PushResult::kFull;
  }
  bulk_bytes_ += message.envelope.size();
  bulk_.push_back(std::move(message));
  return PushResult::kQueued;
}

std::optional<OutgoingMessage> SendQueue::PopControl() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (control_.empty()) return std::nullopt;
  OutgoingMessage m = std::move(control_.front());
  control_.pop_front();
  return m;
}

std::optional<OutgoingMessage> SendQueue::PopBulk() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (bulk_.empty()) return std::nullopt;
  OutgoingMessage m = std::move(bulk_.front());
  bulk_.pop_front();
  bulk_bytes_ -= m.envelope.size();
  return m;
}

void SendQueue::ReplaceBulk(std::vector<OutgoingMessage> messages) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  bulk_.clear();
  bulk_bytes_ = 0;
  for (OutgoingMessage& m : messages) {
    bulk_bytes_ += m.envelope.size();
    bulk_.push_back(std::move(m));
  }
}

void SendQueue::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  control_.clear();
  bulk_.clear();
  bulk_bytes_ = 0;
}

size_t SendQueue::control_size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return control_.size();
}
size_t SendQueue::bulk_size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bulk_.size();
}
size_t SendQueue::bulk_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bulk_bytes_;
}

const char* PushResultName(SendQueue::PushResult result) {
  switch (result) {
    case SendQueue::PushResult::kQueued: return "queued";
    case SendQueue::PushResult::kReplaced: return "replaced";
    case SendQueue::PushResult::kFull: return "queue full";
    case SendQueue::PushResult::kClosed: return "queue closed";
  }
  return "?";
}

}  // namespace dslam::common
