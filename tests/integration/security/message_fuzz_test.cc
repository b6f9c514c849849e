// Runs the message fuzz target's entry point (tests/fuzz/message_fuzz.cc: every FromProto on
// arbitrary protobuf bytes) over a bounded number of seeded random inputs and mutations of
// valid messages of every type: nothing may crash, and what converts must round-trip.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "fuzz_seeds.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace dslam::common {
namespace {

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
  const Result<std::vector<std::string>> all = testing::MessageSeeds();
  ASSERT_TRUE(all.ok()) << all.message();
  const std::vector<std::string>& seeds = *all;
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
