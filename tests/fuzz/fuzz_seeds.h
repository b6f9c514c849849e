// The valid inputs both libFuzzer targets start from, in one place: the seed corpora
// (write_seeds) and the bounded fuzz tests of the normal build (tests/integration/security)
// take them from here.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::common::testing {

// frame_decoder_fuzz inputs: a split byte, then one wire frame of every map and handshake
// message.
Result<std::vector<std::string>> FrameDecoderSeeds();

// message_fuzz inputs: a type byte, then the serialized protobuf message of every type
// tests/fuzz/message_fuzz.cc converts.
Result<std::vector<std::string>> MessageSeeds();

}  // namespace dslam::common::testing
