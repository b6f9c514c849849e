#include <gtest/gtest.h>

#include <random>

#include "common/net/frame.h"

namespace dslam::common {
namespace {

std::string Concat(const std::vector<std::string>& payloads) {
  std::string out;
  for (const auto& p : payloads) out += EncodeFrame(p);
  return out;
}

TEST(FrameDecoder, HeaderIsBigEndianLength) {
  const std::string frame = EncodeFrame("abc");
  ASSERT_EQ(frame.size(), 7u);
  EXPECT_EQ(frame.substr(0, 4), std::string("\0\0\0\3", 4));
  const std::string big = EncodeFrame(std::string(0x010203, 'x'));
  EXPECT_EQ(big.substr(0, 4), std::string("\0\1\2\3", 4));
}

TEST(FrameDecoder, WholeStreamAtOnce) {
  const std::vector<std::string> payloads = {"a", std::string(1000, 'b'), "ccc"};
  FrameDecoder decoder(1 << 20);
  std::vector<std::string> frames;
  const std::string stream = Concat(payloads);
  ASSERT_TRUE(decoder.Feed(stream.data(), stream.size(), &frames).ok());
  EXPECT_EQ(frames, payloads);
  EXPECT_FALSE(decoder.mid_frame());
}

TEST(FrameDecoder, OneByteAtATime) {
  std::vector<std::string> payloads;
  std::mt19937 rng(1);
  for (int i = 0; i < 50; ++i) {
    std::string p(1 + rng() % 300, '\0');
    for (char& c : p) c = static_cast<char>(rng());
    payloads.push_back(p);
  }
  const std::string stream = Concat(payloads);
  FrameDecoder decoder(1 << 20);
  std::vector<std::string> frames;
  for (size_t i = 0; i < stream.size(); ++i) {
    ASSERT_TRUE(decoder.Feed(&stream[i], 1, &frames).ok());
    if (i + 1 < stream.size()) {
      EXPECT_LT(frames.size(), payloads.size());
    }
  }
  EXPECT_EQ(frames, payloads);
  EXPECT_FALSE(decoder.mid_frame());
}

TEST(FrameDecoder, RandomSplits) {
  const std::vector<std::string> payloads = {std::string(70000, 'q'), "x", std::string(5, 'z')};
  const std::string stream = Concat(payloads);
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    FrameDecoder decoder(1 << 20);
    std::vector<std::string> frames;
    size_t at = 0;
    while (at < stream.size()) {
      const size_t n = std::min<size_t>(stream.size() - at, 1 + rng() % 5000);
      ASSERT_TRUE(decoder.Feed(stream.data() + at, n, &frames).ok());
      at += n;
    }
    EXPECT_EQ(frames, payloads);
  }
}

TEST(FrameDecoder, OversizedFrameIsAnErrorAndSticky) {
  FrameDecoder decoder(1000);
  std::vector<std::string> frames;
  const std::string header("\xff\xff\xff\xff", 4);
  const Status status = decoder.Feed(header.data(), header.size(), &frames);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("exceeds the maximum of 1000"), std::string::npos);
  const std::string good = EncodeFrame("ok");
  EXPECT_FALSE(decoder.Feed(good.data(), good.size(), &frames).ok());
  EXPECT_TRUE(frames.empty());
}

TEST(FrameDecoder, LimitIsInclusive) {
  FrameDecoder decoder(10);
  std::vector<std::string> frames;
  const std::string ten = EncodeFrame(std::string(10, 'a'));
  ASSERT_TRUE(decoder.Feed(ten.data(), ten.size(), &frames).ok());
  const std::string eleven = EncodeFrame(std::string(11, 'a'));
  EXPECT_FALSE(decoder.Feed(eleven.data(), eleven.size(), &frames).ok());
  EXPECT_EQ(frames.size(), 1u);
}

TEST(FrameDecoder, EmptyFrameIsAnError) {
  FrameDecoder decoder;
  std::vector<std::string> frames;
  const std::string zero("\0\0\0\0", 4);
  EXPECT_FALSE(decoder.Feed(zero.data(), zero.size(), &frames).ok());
}

TEST(FrameDecoder, TruncatedFrameIsReportedMidFrame) {
  FrameDecoder decoder;
  std::vector<std::string> frames;
  const std::string frame = EncodeFrame(std::string(100, 'a'));
  ASSERT_TRUE(decoder.Feed(frame.data(), 50, &frames).ok());
  EXPECT_TRUE(frames.empty());
  EXPECT_TRUE(decoder.mid_frame());
  FrameDecoder header_only;
  ASSERT_TRUE(header_only.Feed(frame.data(), 2, &frames).ok());
  EXPECT_TRUE(header_only.mid_frame());
}

TEST(FrameDecoder, FramesBeforeAnErrorAreDelivered) {
  FrameDecoder decoder(100);
  std::vector<std::string> frames;
  const std::string stream = EncodeFrame("first") + std::string("\x7f\x00\x00\x00", 4);
  EXPECT_FALSE(decoder.Feed(stream.data(), stream.size(), &frames).ok());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], "first");
}

}  // namespace
}  // namespace dslam::common
