#include "common/net/frame.h"

#include <algorithm>

namespace dslam::common {

void AppendFrameHeader(size_t payload_size, std::string* out) {
  CHECK_LE(payload_size, size_t{0xffffffffu}) << "frame payload does not fit a 32-bit length";
  const uint32_t n = static_cast<uint32_t>(payload_size);
  out->push_back(static_cast<char>(n >> 24));
  out->push_back(static_cast<char>(n >> 16));
  out->push_back(static_cast<char>(n >> 8));
  out->push_back(static_cast<char>(n));
}

std::string EncodeFrame(std::string_view payload) {
  std::string out;
  out.reserve(kFrameHeaderBytes + payload.size());
  AppendFrameHeader(payload.size(), &out);
  out.append(payload);
  return out;
}

FrameDecoder::FrameDecoder(size_t max_frame_bytes) : max_frame_bytes_(max_frame_bytes) {}

Status FrameDecoder::Feed(const char* data, size_t size, std::vector<std::string>* frames) {
  if (!error_.empty()) return Status::Error(error_);
  while (size > 0) {
    if (!in_payload_) {
      const size_t n = std::min(size, kFrameHeaderBytes - header_fill_);
      std::copy(data, data + n, header_ + header_fill_);
      header_fill_ += n;
      data += n;
      size -= n;
      if (header_fill_ < kFrameHeaderBytes) break;
      const auto* h = reinterpret_cast<const uint8_t*>(header_);
      payload_size_ = (size_t{h[0]} << 24) | (size_t{h[1]} << 16) | (size_t{h[2]} << 8) | h[3];
      header_fill_ = 0;
      if (payload_size_ == 0) {
        error_ = "empty frame (length 0)";
      } else if (payload_size_ > max_frame_bytes_) {
        error_ = "frame of " + std::to_string(payload_size_) + " bytes exceeds the maximum of " +
                 std::to_string(max_frame_bytes_);
      }
      if (!error_.empty()) return Status::Error(error_);
      in_payload_ = true;
      payload_.clear();
      // Reserve in steps: a peer announcing 64 MiB must send it before we hold it all.
      payload_.reserve(std::min(payload_size_, size_t{1} << 20));
    }
    const size_t n = std::min(size, payload_size_ - payload_.size());
    payload_.append(data, n);
    data += n;
    size -= n;
    if (payload_.size() == payload_size_) {
      frames->push_back(std::move(payload_));
      payload_ = std::string();
      in_payload_ = false;
    }
  }
  return Status::Ok();
}

}  // namespace dslam::common
