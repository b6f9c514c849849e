#include "common/net/fragment_assembler.h"

#include <algorithm>

namespace dslam::common {

Result<std::optional<std::string>> FragmentAssembler::Add(Fragment fragment) {
  if (!in_progress_) {
    if (fragment.offset != 0) return Status::Error("fragment does not start at offset 0");
    if (fragment.total_bytes > max_message_bytes_) {
      return Status::Error("fragmented message of " + std::to_string(fragment.total_bytes) +
                           " bytes exceeds the maximum of " + std::to_string(max_message_bytes_));
    }
    in_progress_ = true;
    message_id_ = fragment.message_id;
    total_bytes_ = fragment.total_bytes;
    buffer_.clear();
    buffer_.reserve(std::min<uint64_t>(total_bytes_, uint64_t{8} << 20));
  } else if (fragment.message_id != message_id_ || fragment.total_bytes != total_bytes_ ||
             fragment.offset != buffer_.size()) {
    return Status::Error("fragment out of order (message " + std::to_string(fragment.message_id) +
                         " offset " + std::to_string(fragment.offset) + ", expected message " +
                         std::to_string(message_id_) + " offset " +
                         std::to_string(buffer_.size()) + ")");
  }
  if (fragment.data.size() > total_bytes_ - buffer_.size())
    return Status::Error("fragment extends past its message");
  buffer_.append(fragment.data);
  if (buffer_.size() < total_bytes_) return std::optional<std::string>();
  in_progress_ = false;
  std::string whole;
  whole.swap(buffer_);
  return std::optional<std::string>(std::move(whole));
}

std::vector<Fragment> SplitIntoFragments(const std::string& envelope, uint64_t message_id,
                                         size_t part_bytes) {
  CHECK_GT(part_bytes, 0u);
  std::vector<Fragment> parts;
  for (size_t offset = 0; offset < envelope.size(); offset += part_bytes) {
    Fragment f;
    f.message_id = message_id;
    f.total_bytes = envelope.size();
    f.offset = offset;
    f.data = envelope.substr(offset, part_bytes);
    parts.push_back(std::move(f));
  }
  return parts;
}

}  // namespace dslam::common
