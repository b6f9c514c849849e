// Runs the message fuzz target's entry point (tests/fuzz/message_fuzz.cc: every FromProto on
// arbitrary protobuf bytes) over a bounded number of seeded random inputs and mutations of
// valid messages of every type: nothing may crash, and what converts must round-trip.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "common/wire/proto_convert.h"
#include "test_messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace dslam::common {
namespace {

template <typename Proto>
std::string Seed(uint8_t type, const Proto& message) {
  return std::string(1, static_cast<char>(type)) + message.SerializeAsString();
}

// Inputs the libFuzzer target once crashed on (tests/fuzz/regressions/message/): each must
// now go through cleanly (a keyframe whose depth range made the decoded variance overflow
// to inf was accepted by FromProto and refused by ToProto).
TEST(MessageFuzz, FormerCrashesAreHandled) {
  int n = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(DSLAM_SOURCE_DIR) + "/tests/fuzz/regressions/message")) {
    std::ifstream in(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), 0);
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(MessageFuzz, EveryFromProtoOnRandomAndMutatedMessages) {
  std::vector<std::string> seeds;
  {
    proto::Sim3 sim3;
    ToProto(testing::MakeTestSim3(3), &sim3);
    seeds.push_back(Seed(0, sim3));
    proto::Hello hello;
    ToProto(Hello{1, NodeRole::kEnode, kProtocolVersion, "127.0.0.1:7000", "dslam", std::string(kAuthNonceBytes, 'n')},
            &hello);
    seeds.push_back(Seed(2, hello));
    proto::Fragment fragment;
    ToProto(Fragment{1, 100, 10, "0123456789"}, &fragment);
    seeds.push_back(Seed(7, fragment));
    proto::Keyframe kf;
    ASSERT_TRUE(ToProto(testing::MakeTestKeyframe(1, 2, 64, 48, 5), DepthCodecOptions(), &kf).ok());
    seeds.push_back(Seed(10, kf));
    proto::PoseGraph graph;
    ToProto(testing::MakeTestPoseGraph(1, 3), &graph);
    seeds.push_back(Seed(11, graph));
    proto::LoopClosureCommand loop;
    ToProto(testing::MakeTestLoopClosure(1), &loop);
    seeds.push_back(Seed(12, loop));
    proto::MergeCommand merge;
    ToProto(testing::MakeTestMerge(2), &merge);
    seeds.push_back(Seed(13, merge));
    proto::VirtualObject object;
    ToProto(testing::MakeTestObject(1), &object);
    seeds.push_back(Seed(13 + 14, object));
  }
  std::mt19937 rng(4321);
  const int kInputs = 4000;
  for (int i = 0; i < kInputs; ++i) {
    std::string input;
    if (i % 3 == 0) {
      input.resize(1 + rng() % 256);
      for (char& c : input) c = static_cast<char>(rng());
    } else {
      input = seeds[rng() % seeds.size()];
      const int flips = 1 + static_cast<int>(rng() % 6);
      for (int f = 0; f < flips; ++f) input[1 + rng() % (input.size() - 1)] = static_cast<char>(rng());
      if (rng() % 4 == 0) input.resize(1 + rng() % input.size());
    }
    ASSERT_EQ(LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size()), 0);
  }
  RecordProperty("inputs", kInputs);
}

}  // namespace
}  // namespace dslam::common
