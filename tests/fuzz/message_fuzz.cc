// libFuzzer target: every wire message's FromProto on arbitrary protobuf bytes. The first
// byte picks the message type, the rest is parsed as that protobuf message and converted;
// nothing may crash, hang or leak, and whatever converts must convert back (ToProto) and
// again (FromProto) without error: FromProto never accepts what ToProto cannot represent.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <type_traits>

#include "common/wire/proto_convert.h"

namespace {

using namespace dslam::common;

[[noreturn]] void Fail(const char* step, const Status& s) {
  std::fprintf(stderr, "message_fuzz: %s failed on a value FromProto accepted: %s\n", step, s.message().c_str());
  std::abort();
}

template <typename Proto, typename Value>
void RoundTrip(const uint8_t* data, size_t size) {
  Proto in;
  if (!in.ParseFromArray(data, static_cast<int>(size))) return;
  Value value;
  if (!FromProto(in, &value).ok()) return;
  Proto again;
  if constexpr (std::is_same_v<Value, Keyframe> || std::is_same_v<Value, MapTransfer>) {
    if (const Status s = ToProto(value, DepthCodecOptions::Lossless(), &again); !s.ok()) Fail("ToProto", s);
  } else {
    ToProto(value, &again);
  }
  Value back;
  if (const Status s = FromProto(again, &back); !s.ok()) Fail("FromProto of ToProto's output", s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace p = dslam::proto;
  // Parsing invalid UTF-8 into string fields is expected here; protobuf need not say so.
  static const bool quiet = (google::protobuf::SetLogHandler(nullptr), true);
  (void)quiet;
  if (size == 0) return 0;
  const uint8_t* body = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 14) {
    case 0: RoundTrip<p::Sim3, Sim3d>(body, n); break;
    case 1: RoundTrip<p::CameraIntrinsics, PinholeCamera>(body, n); break;
    case 2: RoundTrip<p::Hello, Hello>(body, n); break;
    case 3: RoundTrip<p::HelloAck, HelloAck>(body, n); break;
    case 4: RoundTrip<p::HelloRefuse, HelloRefuse>(body, n); break;
    case 5: RoundTrip<p::Heartbeat, Heartbeat>(body, n); break;
    case 6: RoundTrip<p::Ack, Ack>(body, n); break;
    case 7: RoundTrip<p::Fragment, Fragment>(body, n); break;
    case 8: RoundTrip<p::AuthChallenge, AuthChallenge>(body, n); break;
    case 9: RoundTrip<p::AuthResponse, AuthResponse>(body, n); break;
    case 10: RoundTrip<p::Keyframe, Keyframe>(body, n); break;
    case 11: RoundTrip<p::PoseGraph, PoseGraph>(body, n); break;
    case 12: RoundTrip<p::LoopClosureCommand, LoopClosureCommand>(body, n); break;
    default:
      switch (data[0] / 14 % 3) {
        case 0: RoundTrip<p::MergeCommand, MergeCommand>(body, n); break;
        case 1: RoundTrip<p::VirtualObject, VirtualObject>(body, n); break;
        default: RoundTrip<p::MapTransfer, MapTransfer>(body, n); break;
      }
  }
  return 0;
}
