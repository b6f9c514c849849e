// One keyframe per file, for diagnostics (enode --dump-keyframes, dslam-inspect): the wire
// encoding of a keyframe Envelope (common/wire/codec.h) behind an 8-byte magic and the
// payload length, so a truncated or foreign file is refused with a clear message instead of
// decoding as a shorter keyframe. Image as PNG (lossless) and depth/variance on 16-bit log
// codes (relative error below 1e-4 over a 1000:1 range, far below any depth estimate's noise).
// Keyframes of node 0 (a standalone enode, no --node-id) are read like any other: the wire
// refuses node id 0 (unset), a node's own file does not.
#pragma once

#include <string>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::common {

inline constexpr char kKeyframeFileMagic[8] = {'D', 'S', 'L', 'M', 'K', 'F', '0', '1'};
inline constexpr const char* kKeyframeFileExtension = ".dkf";

// "<node>_<local>.dkf", e.g. 1_000042.dkf.
std::string KeyframeFileName(KeyframeId id);

// Durably, with common::AtomicFile: a reader never sees a partial file.
Status WriteKeyframeFile(const Keyframe& keyframe, const std::string& path);
Result<Keyframe> ReadKeyframeFile(const std::string& path);

}  // namespace dslam::common
