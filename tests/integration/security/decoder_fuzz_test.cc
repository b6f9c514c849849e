// Runs the fuzz target's entry point (tests/fuzz/frame_decoder_fuzz.cc) over a bounded
// number of seeded random inputs and mutations of valid frames: nothing may crash or hang.
#include <gtest/gtest.h>

#include <random>

#include "common/net/frame.h"
#include "common/wire/codec.h"
#include "test_messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace dslam::common {
namespace {

TEST(DecoderFuzz, RandomBytesAndMutatedFrames) {
  std::mt19937 rng(1234);
  std::vector<std::string> seeds;
  for (const Message& m :
       {Message(testing::MakeTestKeyframe(1, 2, 64, 48, 5)), Message(testing::MakeTestPoseGraph(1, 3)),
        Message(testing::MakeTestMerge(2)), Message(Hello{1, NodeRole::kEnode, 1, "", "x", ""})}) {
    auto bytes = Encode(Envelope{kProtocolVersion, 1, 1, m});
    ASSERT_TRUE(bytes.ok());
    seeds.push_back(std::string(1, '\x07') + EncodeFrame(*bytes));
    // The seed as the target reads it (split byte, then the stream) holds one valid frame.
    FrameDecoder decoder;
    std::vector<std::string> frames;
    ASSERT_TRUE(decoder.Feed(seeds.back().data() + 1, seeds.back().size() - 1, &frames).ok());
    ASSERT_EQ(frames.size(), 1u);
    ASSERT_TRUE(Decode(frames[0]).ok());
  }
  for (int i = 0; i < 3000; ++i) {
    std::string input;
    if (i % 2 == 0) {
      input.resize(rng() % 512);
      for (char& c : input) c = static_cast<char>(rng());
    } else {
      input = seeds[rng() % seeds.size()];
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int f = 0; f < flips; ++f) input[rng() % input.size()] = static_cast<char>(rng());
      if (rng() % 4 == 0) input.resize(rng() % input.size());
    }
    EXPECT_EQ(LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size()),
              0);
  }
}

}  // namespace
}  // namespace dslam::common
