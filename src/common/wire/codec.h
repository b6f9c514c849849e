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

}  // namespace dslam::common
