// Seed corpora for the libFuzzer targets, so that fuzzing starts from valid input and
// mutates from there: write_seeds DIR writes DIR/frame_decoder (a split byte, then wire
// frames of every map and handshake message) and DIR/message (a type byte, then the
// serialized protobuf message, as tests/fuzz/message_fuzz.cc reads them).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "common/net/frame.h"
#include "common/wire/codec.h"
#include "common/wire/proto_convert.h"
#include "test_messages.h"

namespace {

using namespace dslam::common;
namespace proto = dslam::proto;

void Write(const std::filesystem::path& dir, int n, const std::string& bytes) {
  std::ofstream(dir / ("seed" + std::to_string(n)), std::ios::binary) << bytes;
}

template <typename Proto>
std::string Typed(uint8_t type, const Proto& message) {
  return std::string(1, static_cast<char>(type)) + message.SerializeAsString();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_seeds DIR\n";
    return 2;
  }
  const std::filesystem::path frames = std::filesystem::path(argv[1]) / "frame_decoder";
  const std::filesystem::path messages = std::filesystem::path(argv[1]) / "message";
  std::filesystem::create_directories(frames);
  std::filesystem::create_directories(messages);

  const Keyframe kf = testing::MakeTestKeyframe(1, 2, 64, 48, 5);
  const Hello hello{1, NodeRole::kEnode, kProtocolVersion, "127.0.0.1:7000", "dslam", std::string(kAuthNonceBytes, 'n')};
  int n = 0;
  for (const Message& m : {Message(kf), Message(testing::MakeTestPoseGraph(1, 3)), Message(testing::MakeTestMerge(2)),
                           Message(testing::MakeTestLoopClosure(1)), Message(testing::MakeTestObject(1)), Message(hello),
                           Message(Ack{7}), Message(Heartbeat{123})}) {
    auto bytes = Encode(Envelope{kProtocolVersion, 1, 1, m});
    if (!bytes.ok()) {
      std::cerr << bytes.message() << "\n";
      return 1;
    }
    Write(frames, n++, std::string(1, '\x07') + EncodeFrame(*bytes));
  }

  n = 0;
  proto::Sim3 sim3;
  ToProto(testing::MakeTestSim3(3), &sim3);
  Write(messages, n++, Typed(0, sim3));
  proto::CameraIntrinsics camera;
  ToProto(kf.camera, &camera);
  Write(messages, n++, Typed(1, camera));
  proto::Hello hello_proto;
  ToProto(hello, &hello_proto);
  Write(messages, n++, Typed(2, hello_proto));
  proto::Fragment fragment;
  ToProto(Fragment{1, 100, 10, "0123456789"}, &fragment);
  Write(messages, n++, Typed(7, fragment));
  proto::Keyframe kf_proto;
  if (!ToProto(kf, DepthCodecOptions(), &kf_proto).ok()) return 1;
  Write(messages, n++, Typed(10, kf_proto));
  proto::PoseGraph graph;
  ToProto(testing::MakeTestPoseGraph(1, 3), &graph);
  Write(messages, n++, Typed(11, graph));
  proto::LoopClosureCommand loop;
  ToProto(testing::MakeTestLoopClosure(1), &loop);
  Write(messages, n++, Typed(12, loop));
  proto::MergeCommand merge;
  ToProto(testing::MakeTestMerge(2), &merge);
  Write(messages, n++, Typed(13, merge));
  proto::VirtualObject object;
  ToProto(testing::MakeTestObject(1), &object);
  Write(messages, n++, Typed(13 + 14, object));
  std::cout << "seed corpora in " << argv[1] << "\n";
  return 0;
}
