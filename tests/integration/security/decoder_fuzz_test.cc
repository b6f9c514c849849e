// Runs the fuzz target's entry point (tests/fuzz/frame_decoder_fuzz.cc) over a bounded
// number of seeded random inputs and mutations of valid frames: nothing may crash or hang.
#include <gtest/gtest.h>

#include <random>

#include "common/net/frame.h"
#include "common/wire/codec.h"
#include "fuzz_seeds.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace dslam::common {
namespace {

TEST(DecoderFuzz, RandomBytesAndMutatedFrames) {
  std::mt19937 rng(1234);
  const Result<std::vector<std::string>> all = testing::FrameDecoderSeeds();
  ASSERT_TRUE(all.ok()) << all.message();
  const std::vector<std::string>& seeds = *all;
  for (const std::string& seed : seeds) {
    // The seed as the target reads it (split byte, then the stream) holds one valid frame.
    FrameDecoder decoder;
    std::vector<std::string> frames;
    ASSERT_TRUE(decoder.Feed(seed.data() + 1, seed.size() - 1, &frames).ok());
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
