#include "fuzz_seeds.h"

#include "common/net/frame.h"
#include "common/wire/codec.h"
#include "common/wire/proto_convert.h"
#include "test_messages.h"

namespace dslam::common::testing {
namespace {

template <typename Proto>
std::string Typed(uint8_t type, const Proto& message) {
  return std::string(1, static_cast<char>(type)) + message.SerializeAsString();
}

Keyframe SeedKeyframe() { return MakeTestKeyframe(1, 2, 64, 48, 5); }

Hello SeedHello() {
  return Hello{1, NodeRole::kEnode, kProtocolVersion, "127.0.0.1:7000", "dslam",
               std::string(kAuthNonceBytes, 'n')};
}

}  // namespace

Result<std::vector<std::string>> FrameDecoderSeeds() {
  std::vector<std::string> seeds;
  for (const Message& m : {Message(SeedKeyframe()), Message(MakeTestPoseGraph(1, 3)),
                           Message(MakeTestMerge(2)), Message(MakeTestLoopClosure(1)),
                           Message(MakeTestObject(1)), Message(SeedHello()), Message(Ack{7}),
                           Message(Heartbeat{123})}) {
    Result<std::string> bytes = Encode(Envelope{kProtocolVersion, 1, 1, m});
    if (!bytes.ok()) return bytes.status();
    seeds.push_back(std::string(1, '\x07') + EncodeFrame(*bytes));
  }
  return seeds;
}

Result<std::vector<std::string>> MessageSeeds() {
  std::vector<std::string> seeds;
  proto::Sim3 sim3;
  ToProto(MakeTestSim3(3), &sim3);
  seeds.push_back(Typed(0, sim3));
  proto::CameraIntrinsics camera;
  ToProto(SeedKeyframe().camera, &camera);
  seeds.push_back(Typed(1, camera));
  proto::Hello hello;
  ToProto(SeedHello(), &hello);
  seeds.push_back(Typed(2, hello));
  proto::Fragment fragment;
  ToProto(Fragment{1, 100, 10, "0123456789"}, &fragment);
  seeds.push_back(Typed(7, fragment));
  proto::Keyframe kf;
  if (Status s = ToProto(SeedKeyframe(), DepthCodecOptions(), &kf); !s.ok()) return s;
  seeds.push_back(Typed(10, kf));
  proto::PoseGraph graph;
  ToProto(MakeTestPoseGraph(1, 3), &graph);
  seeds.push_back(Typed(11, graph));
  proto::LoopClosureCommand loop;
  ToProto(MakeTestLoopClosure(1), &loop);
  seeds.push_back(Typed(12, loop));
  proto::MergeCommand merge;
  ToProto(MakeTestMerge(2), &merge);
  seeds.push_back(Typed(13, merge));
  proto::VirtualObject object;
  ToProto(MakeTestObject(1), &object);
  seeds.push_back(Typed(13 + 14, object));
  return seeds;
}

}  // namespace dslam::common::testing
