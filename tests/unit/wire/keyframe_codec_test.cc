// Size budget and error bounds of the keyframe compression.
#include <gtest/gtest.h>

#include <cmath>

#include "common/wire/codec.h"
#include "common/wire/keyframe_codec.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

TEST(KeyframeCodec, SemiDenseDepthOf640x480IsWellUnder40KB) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1);
  const double fraction = testing::SemiDenseFraction(kf);
  ASSERT_NEAR(fraction, 0.15, 0.01);
  auto depth = CompressDepth(kf.inv_depth, kf.variance, DepthCodecOptions());
  ASSERT_TRUE(depth.ok()) << depth.message();
  const size_t depth_bytes = depth->mask.size() + depth->inv_depth.size() + depth->variance.size();
  // Raw: 46k pixels x 2 floats = 368 KB.
  EXPECT_LT(depth_bytes, 32u * 1024) << "mask " << depth->mask.size() << " inv_depth "
                                     << depth->inv_depth.size() << " variance "
                                     << depth->variance.size();
  auto png = EncodePng(kf.image, DepthCodecOptions().png_compression);
  ASSERT_TRUE(png.ok());
  auto whole = Encode(Envelope{kProtocolVersion, 1, 1, kf});
  ASSERT_TRUE(whole.ok());
  const size_t features_bytes = kf.features.size() * (32 + 9 * 5);  // descriptor + fields
  EXPECT_LT(whole->size(), png->size() + 40u * 1024 + features_bytes);
  std::printf("keyframe 640x480, %.1f%% semi-dense: depth %zu B, image PNG %zu B, "
              "total envelope %zu B\n",
              100 * fraction, depth_bytes, png->size(), whole->size());
}

TEST(KeyframeCodec, QuantisationErrorWithinBoundForManyRanges) {
  for (int bits : {8, 12, 16}) {
    for (float range : {1.5f, 10.f, 1000.f}) {
      cv::Mat d = cv::Mat::zeros(50, 60, CV_32FC1), v = cv::Mat::zeros(50, 60, CV_32FC1);
      int k = 0;
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; x += 2, ++k) {
          d.at<float>(y, x) = 0.1f * std::pow(range, (k % 997) / 996.f);
          v.at<float>(y, x) = (k % 13 == 0) ? 0.f : 1e-4f * std::pow(range, (k % 101) / 100.f);
        }
      DepthCodecOptions options;
      options.inv_depth_bits = bits;
      options.variance_bits = bits;
      auto c = CompressDepth(d, v, options);
      ASSERT_TRUE(c.ok());
      cv::Mat d2, v2;
      ASSERT_TRUE(DecompressDepth(*c, d.cols, d.rows, &d2, &v2).ok());
      const double d_bound = LogQuantisationRelativeError(0.1, 0.1 * range, 1 << bits);
      const double v_bound = LogQuantisationRelativeError(1e-4, 1e-4 * range, (1 << bits) - 1);
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; ++x) {
          const float a = d.at<float>(y, x), b = d2.at<float>(y, x);
          if (a == 0.f) {
            ASSERT_EQ(b, 0.f);
            continue;
          }
          ASSERT_LE(std::abs(b - a) / a, d_bound * 1.001 + 1e-6) << bits << " " << range;
          const float va = v.at<float>(y, x), vb = v2.at<float>(y, x);
          if (va == 0.f) {
            ASSERT_EQ(vb, 0.f);  // exact zeros survive
          } else {
            ASSERT_LE(std::abs(vb - va) / va, v_bound * 1.001 + 1e-6) << bits << " " << range;
          }
        }
    }
  }
}

TEST(KeyframeCodec, RejectsNonFiniteDepth) {
  cv::Mat d = cv::Mat::zeros(4, 4, CV_32FC1), v = cv::Mat::zeros(4, 4, CV_32FC1);
  d.at<float>(1, 1) = INFINITY;
  EXPECT_FALSE(CompressDepth(d, v, DepthCodecOptions()).ok());
  d.at<float>(1, 1) = 1.f;
  v.at<float>(1, 1) = NAN;
  EXPECT_FALSE(CompressDepth(d, v, DepthCodecOptions()).ok());
}

TEST(KeyframeCodec, DecompressRejectsInconsistentCounts) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1, 80, 60, 0, DescriptorType::kNone);
  auto c = CompressDepth(kf.inv_depth, kf.variance, DepthCodecOptions());
  ASSERT_TRUE(c.ok());
  cv::Mat d, v;
  CompressedDepth bad = *c;
  bad.valid_count += 1;
  EXPECT_FALSE(DecompressDepth(bad, 80, 60, &d, &v).ok());
  bad = *c;
  bad.inv_depth.resize(bad.inv_depth.size() / 2);
  EXPECT_FALSE(DecompressDepth(bad, 80, 60, &d, &v).ok());
  bad = *c;
  EXPECT_FALSE(DecompressDepth(bad, 81, 60, &d, &v).ok());  // mask size differs
  bad = *c;
  bad.inv_depth_min = NAN;
  EXPECT_FALSE(DecompressDepth(bad, 80, 60, &d, &v).ok());
  EXPECT_TRUE(DecompressDepth(*c, 80, 60, &d, &v).ok());
}

TEST(KeyframeCodec, PngRejectsOversizedAndColourImages) {
  EXPECT_FALSE(EncodePng(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(1)), 3).ok());
  EXPECT_FALSE(EncodePng(cv::Mat(), 3).ok());
  auto png = EncodePng(cv::Mat(8, 8, CV_8UC1, cv::Scalar(5)), 3);
  ASSERT_TRUE(png.ok());
  std::string huge = *png;
  huge[16] = 0x00, huge[17] = 0x00, huge[18] = 0x20, huge[19] = 0x00;  // width 8192
  auto decoded = DecodePng(huge);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.message().find("outside"), std::string::npos) << decoded.message();
  EXPECT_FALSE(DecodePng("not a png at all, not a png at all").ok());
  std::string truncated = png->substr(0, png->size() - 20);
  EXPECT_FALSE(DecodePng(truncated).ok());
  EXPECT_TRUE(DecodePng(*png).ok());
}

}  // namespace
}  // namespace dslam::common
