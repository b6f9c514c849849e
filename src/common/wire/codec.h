// Envelope <-> bytes (one serialized dslam.proto.Envelope). Decode validates everything it
// reads (sizes, finite numbers, node ids, quaternion norms, descriptor sizes) and returns an
// error Status that says what was wrong; it never throws or aborts on bad input.
#pragma once

#include <string>
#include <string_view>

#include "common/core/status.h"
#include "common/wire/keyframe_codec.h"
#include "common/wire/messages.h"

namespace dslam::common {

struct CodecOptions {
  DepthCodecOptions depth;
};

Result<std::string> Encode(const Envelope& envelope, const CodecOptions& options = {});
Result<Envelope> Decode(std::string_view bytes);

// Where the bytes of one keyframe envelope go (tools/wirestats, docs/protocol.md).
struct KeyframeWireSize {
  size_t total = 0;  // the serialized Envelope
  size_t image = 0;
  size_t depth_mask = 0, depth_inv_depth = 0, depth_variance = 0;
  size_t features = 0;     // the feature list, descriptors included
  size_t descriptors = 0;  // descriptor payload bytes alone
};
// The keyframe with inverse depth and variance kept only where V < t * D (converged
// depth), as the enode sends it to the mnode and peers; t <= 0 keeps everything.
Keyframe WithConfidentDepthOnly(const Keyframe& kf, double t);

Result<KeyframeWireSize> MeasureKeyframe(uint32_t sender, const Keyframe& keyframe,
                                         const CodecOptions& options = {});

}  // namespace dslam::common
