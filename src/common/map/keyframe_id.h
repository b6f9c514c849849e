// Globally unique keyframe id: map id in the high 32 bits, per-map counter in the low 32.
// Built by the node that makes the keyframe; no global counters.
//
// Map ids: a node's first map has the node's own id (1..65535). After a tracking loss it
// cannot recover from, the node starts sub-map k >= 1, whose keyframes carry the map id
// SubmapId(node, k) = node + k * 65536 and count their local ids from 0 again. MapOwner()
// gives the node back. Printed as "node:local", or "node.k:local" for a sub-map.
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
  std::string ToString() const;
  friend bool operator==(KeyframeId a, KeyframeId b) { return a.Packed() == b.Packed(); }
  friend bool operator!=(KeyframeId a, KeyframeId b) { return !(a == b); }
  friend bool operator<(KeyframeId a, KeyframeId b) { return a.Packed() < b.Packed(); }
};

inline constexpr uint32_t kSubmapShift = 16;
inline constexpr uint32_t MapOwner(uint32_t map) { return map & ((1u << kSubmapShift) - 1); }
inline constexpr uint32_t SubmapIndex(uint32_t map) { return map >> kSubmapShift; }
inline constexpr uint32_t SubmapId(uint32_t node, uint32_t k) { return node | (k << kSubmapShift); }
// "1" for a node's first map, "1.2" for its second sub-map.
inline std::string MapName(uint32_t map) {
  return SubmapIndex(map) == 0 ? std::to_string(map)
                               : std::to_string(MapOwner(map)) + "." + std::to_string(SubmapIndex(map));
}
inline std::string KeyframeId::ToString() const { return MapName(node) + ":" + std::to_string(local); }

}  // namespace dslam::common

template <>
struct std::hash<dslam::common::KeyframeId> {
  size_t operator()(dslam::common::KeyframeId id) const noexcept {
    return std::hash<uint64_t>()(id.Packed());
  }
};
