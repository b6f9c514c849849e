// Length-prefixed framing of the wire protocol: a 4-byte big-endian payload length, then
// the payload (one serialized Envelope). FrameDecoder is a pure byte-in/frames-out state
// machine with no I/O, so it is unit-tested byte by byte and fuzzed (tests/fuzz/).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace dslam::common {

inline constexpr size_t kFrameHeaderBytes = 4;
inline constexpr size_t kDefaultMaxFrameBytes = size_t{64} << 20;  // 64 MiB

// Header + payload. payload.size() must fit in 32 bits (CHECKed).
std::string EncodeFrame(std::string_view payload);
void AppendFrameHeader(size_t payload_size, std::string* out);

class FrameDecoder {
 public:
  explicit FrameDecoder(size_t max_frame_bytes = kDefaultMaxFrameBytes);

  // Consumes `size` bytes and appends the payload of every completed frame to `frames`.
  // A zero or too large length is an error; after an error every call returns it again
  // (the connection must be closed: the byte stream can no longer be trusted).
  Status Feed(const char* data, size_t size, std::vector<std::string>* frames);

  // True while a frame (or its header) is partly received: a peer that closes now vanished
  // mid-frame.
  bool mid_frame() const { return header_fill_ > 0 || in_payload_; }
  size_t max_frame_bytes() const { return max_frame_bytes_; }
  // Declared size of the frame whose payload is being received (0 between frames).
  size_t pending_frame_bytes() const { return in_payload_ ? payload_size_ : 0; }

 private:
  const size_t max_frame_bytes_;
  char header_[kFrameHeaderBytes] = {};
  size_t header_fill_ = 0;
  bool in_payload_ = false;
  size_t payload_size_ = 0;
  std::string payload_;
  std::string error_;  // non-empty once failed
};

}  // namespace dslam::common
