// Globally unique keyframe id: node id in the high 32 bits, per-node counter in the low 32.
// Built by the node that makes the keyframe; no global counters.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

namespace dslam::common {

struct KeyframeId {
  uint32_t node = 0;
  uint32_t local = 0;

  uint64_t Packed() const { return (static_cast<uint64_t>(node) << 32) | local; }
  static KeyframeId FromPacked(uint64_t v) {
    return {static_cast<uint32_t>(v >> 32), static_cast<uint32_t>(v & 0xffffffffu)};
  }
  std::string ToString() const { return std::to_string(node) + ":" + std::to_string(local); }
  friend bool operator==(KeyframeId a, KeyframeId b) { return a.Packed() == b.Packed(); }
  friend bool operator!=(KeyframeId a, KeyframeId b) { return !(a == b); }
  friend bool operator<(KeyframeId a, KeyframeId b) { return a.Packed() < b.Packed(); }
};

}  // namespace dslam::common

template <>
struct std::hash<dslam::common::KeyframeId> {
  size_t operator()(dslam::common::KeyframeId id) const noexcept {
    return std::hash<uint64_t>()(id.Packed());
  }
};
