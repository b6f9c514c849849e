// Reassembles bulk messages that the sender split into Fragment envelopes so that control
// frames could be sent between the parts (docs/protocol.md, "Priorities"). One message at a
// time per connection, parts in order. Pure: no I/O, unit-tested.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/core/status.h"
#include "common/wire/messages.h"

namespace dslam::common {

class FragmentAssembler {
 public:
  explicit FragmentAssembler(size_t max_message_bytes) : max_message_bytes_(max_message_bytes) {}

  // Adds one part. Returns the whole serialized inner Envelope when `fragment` completes
  // it, nullopt while parts are missing, an error for out-of-order or oversized parts.
  Result<std::optional<std::string>> Add(Fragment fragment);
  bool in_progress() const { return in_progress_; }

 private:
  const size_t max_message_bytes_;
  bool in_progress_ = false;
  uint64_t message_id_ = 0;
  uint64_t total_bytes_ = 0;
  std::string buffer_;
};

// Splits a serialized envelope into parts of at most `part_bytes` (> 0).
std::vector<Fragment> SplitIntoFragments(const std::string& envelope, uint64_t message_id,
                                         size_t part_bytes);

}  // namespace dslam::common
