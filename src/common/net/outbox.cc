#include "common/net/outbox.h"

#include <algorithm>

namespace dslam::common {

bool Outbox::Add(const OutgoingMessage& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto replaced = pending_.end();
  if (message.coalesce_key != 0) {
    replaced = std::find_if(pending_.begin(), pending_.end(), [&](const OutgoingMessage& m) {
      return m.coalesce_key == message.coalesce_key;
    });
  }
  const size_t freed = replaced == pending_.end() ? 0 : replaced->envelope.size();
  const size_t count = pending_.size() + (replaced == pending_.end() ? 1 : 0);
  if (count > options_.max_messages || bytes_ - freed + message.envelope.size() > options_.max_bytes)
    return false;
  if (replaced != pending_.end()) {
    bytes_ -= freed;
    pending_.erase(replaced);
  }
  bytes_ += message.envelope.size();
  pending_.push_back(message);
  return true;
}

size_t Outbox::Ack(uint64_t sequence) {
  std::lock_guard<std::mutex> lock(mutex_);
  acked_ = std::max(acked_, sequence);
  size_t removed = 0;
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->sequence <= sequence) {
      bytes_ -= it->envelope.size();
      it = pending_.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  return removed;
}

std::vector<OutgoingMessage> Outbox::Backlog() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {pending_.begin(), pending_.end()};
}

size_t Outbox::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pending_.size();
}

size_t Outbox::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

uint64_t Outbox::acked_sequence() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return acked_;
}

}  // namespace dslam::common
