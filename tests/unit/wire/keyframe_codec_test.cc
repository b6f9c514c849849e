// Size budget and error bounds of the keyframe compression.
#include <gtest/gtest.h>

#include <cmath>

#include "common/map/feature_depth.h"
#include "common/wire/codec.h"
#include "common/wire/keyframe_codec.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

TEST(KeyframeCodec, SemiDenseDepthOf640x480IsWellUnder40KB) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1);
  const double fraction = testing::SemiDenseFraction(kf);
  ASSERT_NEAR(fraction, 0.15, 0.01);
  DepthCodecOptions full_res;
  full_res.depth_downscale = 1;
  auto depth = CompressDepth(kf.inv_depth, kf.variance, full_res);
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
      options.depth_downscale = 1;
      options.inv_depth_bits = bits;
      options.variance_bits = bits;
      options.variance_block = 1;  // per pixel: every value within its own bound
      auto c = CompressDepth(d, v, options);
      ASSERT_TRUE(c.ok());
      cv::Mat d2, v2;
      ASSERT_TRUE(DecompressDepth(*c, d.cols, d.rows, &d2, &v2).ok());
      const double d_bound = LogQuantisationRelativeError(0.1, 0.1 * range, 1 << bits);
      // Variance travels as r = sqrt(V) / D, rounded up by at most one step over r's range.
      double r_min = 1e300, r_max = 0;
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; ++x)
          if (v.at<float>(y, x) > 0) {
            const double r = std::sqrt(v.at<float>(y, x)) / d.at<float>(y, x);
            r_min = std::min(r_min, r), r_max = std::max(r_max, r);
          }
      const double r_step = std::expm1(std::log(r_max / r_min) / ((1 << bits) - 2));
      const double v_low = (1 - d_bound) * (1 - d_bound) * (1 - 1e-5);
      const double v_high = (1 + r_step) * (1 + r_step) * (1 + d_bound) * (1 + d_bound) * (1 + 1e-5);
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
            ASSERT_GE(vb / va, v_low) << bits << " " << range;
            ASSERT_LE(vb / va, v_high) << bits << " " << range;
          }
        }
    }
  }
}

// The default (lossy) codec on a 640x480 keyframe: inverse depth within the log bound
// (0.2 % here), variance never below what was sent and at most the block's largest
// relative sigma (rounded up one step) at the pixel's depth.
TEST(KeyframeCodec, FullResolutionDepthRoundTripErrorIsBounded) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1);
  DepthCodecOptions options;
  options.depth_downscale = 1;

  auto c = CompressDepth(kf.inv_depth, kf.variance, options);
  ASSERT_TRUE(c.ok()) << c.message();
  cv::Mat d2, v2;
  ASSERT_TRUE(DecompressDepth(*c, kf.inv_depth.cols, kf.inv_depth.rows, &d2, &v2).ok());
  const double d_bound =
      LogQuantisationRelativeError(c->inv_depth_min, c->inv_depth_max, 1 << options.inv_depth_bits);
  ASSERT_LT(d_bound, 0.005);
  const int b = options.variance_block;
  const double r_step = std::expm1(std::log(double{c->variance_max} / c->variance_min) /
                                   ((1 << options.variance_bits) - 2));
  ASSERT_LT(r_step, 0.25);
  double worst_d = 0, worst_low_v = 1e300;
  for (int by = 0; by * b < kf.inv_depth.rows; ++by)
    for (int bx = 0; bx * b < kf.inv_depth.cols; ++bx) {
      double r_block = 0;
      for (int y = by * b; y < std::min(by * b + b, kf.inv_depth.rows); ++y)
        for (int x = bx * b; x < std::min(bx * b + b, kf.inv_depth.cols); ++x)
          if (kf.inv_depth.at<float>(y, x) > 0)
            r_block = std::max(r_block, std::sqrt(double{kf.variance.at<float>(y, x)}) /
                                            kf.inv_depth.at<float>(y, x));
      for (int y = by * b; y < std::min(by * b + b, kf.inv_depth.rows); ++y)
        for (int x = bx * b; x < std::min(bx * b + b, kf.inv_depth.cols); ++x) {
          const double di = kf.inv_depth.at<float>(y, x), vi = kf.variance.at<float>(y, x);
          const double dd = d2.at<float>(y, x), vd = v2.at<float>(y, x);
          ASSERT_EQ(di > 0, dd > 0);
          if (di <= 0) continue;
          worst_d = std::max(worst_d, std::abs(dd - di) / di);
          if (vi > 0) worst_low_v = std::min(worst_low_v, vd / vi);
          const double hi = r_block * (1 + r_step) * dd;
          ASSERT_LE(vd, hi * hi * (1 + 1e-5)) << x << "," << y;
        }
    }
  EXPECT_LE(worst_d, d_bound * 1.0001 + 1e-7);
  EXPECT_GT(worst_d, 0.0);
  EXPECT_GE(worst_low_v, (1 - d_bound) * (1 - d_bound) * (1 - 1e-5));
}

// The default wire codec decimates depth 2x2: one sample per block with depth, at the
// block's top-left pixel; its inverse depth within the block's consistent pixels' range
// (plus the log bound), its variance that of the block's most certain pixel (within the
// codec's bounds); nothing else decoded.
TEST(KeyframeCodec, DecimatedDepthRoundTripIsBounded) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1);
  const DepthCodecOptions options;
  ASSERT_EQ(options.depth_downscale, 2);
  auto c = CompressDepth(kf.inv_depth, kf.variance, options);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->downscale, 2u);
  cv::Mat d2, v2;
  ASSERT_TRUE(DecompressDepth(*c, kf.inv_depth.cols, kf.inv_depth.rows, &d2, &v2).ok());
  const double d_bound =
      LogQuantisationRelativeError(c->inv_depth_min, c->inv_depth_max, 1 << options.inv_depth_bits);
  int blocks = 0;
  for (int y = 0; y < kf.inv_depth.rows; ++y)
    for (int x = 0; x < kf.inv_depth.cols; ++x) {
      const float dd = d2.at<float>(y, x), vd = v2.at<float>(y, x);
      if (x % 2 || y % 2) {
        ASSERT_EQ(dd, 0.f) << x << "," << y;
        continue;
      }
      double lo = 1e300, hi = 0, best_v = 1e300;
      for (int yy = y; yy < y + 2; ++yy)
        for (int xx = x; xx < x + 2; ++xx) {
          const float d = kf.inv_depth.at<float>(yy, xx);
          if (!(d > 0)) continue;
          lo = std::min(lo, double{d}), hi = std::max(hi, double{d});
          best_v = std::min(best_v, double{kf.variance.at<float>(yy, xx)});
        }
      ASSERT_EQ(dd > 0, hi > 0) << x << "," << y;
      if (!(dd > 0)) continue;
      ++blocks;
      ASSERT_GE(dd, lo * (1 - d_bound) * (1 - 1e-6)) << x << "," << y;
      ASSERT_LE(dd, hi * (1 + d_bound) * (1 + 1e-6)) << x << "," << y;
      // Rounded up per 4x4 block of samples: never more confident than the best pixel.
      ASSERT_GE(vd, best_v * (1 - d_bound) * (1 - d_bound) * (1 - 1e-5)) << x << "," << y;
    }
  EXPECT_GT(blocks, 0);
  DepthCodecOptions full_res = options;
  full_res.depth_downscale = 1;
  auto full = CompressDepth(kf.inv_depth, kf.variance, full_res);
  ASSERT_TRUE(full.ok());
  const size_t bytes = c->mask.size() + c->inv_depth.size() + c->variance.size();
  const size_t full_bytes = full->mask.size() + full->inv_depth.size() + full->variance.size();
  EXPECT_LT(bytes, full_bytes / 2) << bytes << " vs " << full_bytes;
}

// A block whose pixels disagree (an occlusion edge) is not averaged across the edge.
TEST(KeyframeCodec, DecimationKeepsTheMostCertainSideOfAnEdge) {
  cv::Mat d = cv::Mat::zeros(2, 2, CV_32FC1), v = cv::Mat::zeros(2, 2, CV_32FC1);
  d.at<float>(0, 0) = 1.0f, v.at<float>(0, 0) = 1e-4f;   // near, certain
  d.at<float>(0, 1) = 1.01f, v.at<float>(0, 1) = 4e-4f;  // consistent
  d.at<float>(1, 0) = 0.3f, v.at<float>(1, 0) = 2e-4f;   // background: 35 sigma away
  cv::Mat ds, vs;
  DownscaleDepth(d, v, 2, &ds, &vs);
  ASSERT_EQ(ds.size(), cv::Size(1, 1));
  EXPECT_NEAR(ds.at<float>(0, 0), (1.0 / 1e-4 + 1.01 / 4e-4) / (1 / 1e-4 + 1 / 4e-4), 1e-6);
  EXPECT_EQ(vs.at<float>(0, 0), 1e-4f);
}

TEST(KeyframeCodec, LosslessDepthIsExact) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1, 160, 120, 0, DescriptorType::kNone);
  auto c = CompressDepth(kf.inv_depth, kf.variance, DepthCodecOptions::Lossless());
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->encoding, DepthEncoding::kRawZlib);
  cv::Mat d2, v2;
  ASSERT_TRUE(DecompressDepth(*c, 160, 120, &d2, &v2).ok());
  EXPECT_EQ(cv::norm(d2, kf.inv_depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(v2, kf.variance, cv::NORM_INF), 0.0);
  CompressedDepth bad = *c;
  bad.variance.resize(bad.variance.size() / 2);
  EXPECT_FALSE(DecompressDepth(bad, 160, 120, &d2, &v2).ok());
}

TEST(KeyframeCodec, FeaturesRoundTripExactly) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1, 160, 120, 40, DescriptorType::kOrb);
  std::string bytes(kf.descriptors.ptr<char>(), kf.descriptors.total());
  auto c = CompressFeatures(kf.features, bytes);
  ASSERT_TRUE(c.ok()) << c.message();
  std::vector<Feature> features;
  std::string back;
  ASSERT_TRUE(DecompressFeatures(*c, 1000, 32, &features, &back).ok());
  EXPECT_EQ(back, bytes);
  ASSERT_EQ(features.size(), kf.features.size());
  for (size_t i = 0; i < features.size(); ++i) {
    EXPECT_EQ(features[i].px, kf.features[i].px);
    EXPECT_EQ(features[i].point_in_kf, kf.features[i].point_in_kf);
    EXPECT_EQ(features[i].size, kf.features[i].size);
    EXPECT_EQ(features[i].octave, kf.features[i].octave);
  }
  EXPECT_FALSE(DecompressFeatures(*c, 10, 32, &features, &back).ok());  // over the cap
  CompressedFeatures bad = *c;
  bad.geometry.resize(bad.geometry.size() / 2);
  EXPECT_FALSE(DecompressFeatures(bad, 1000, 32, &features, &back).ok());
  bad = *c;
  bad.count += 1;
  EXPECT_FALSE(DecompressFeatures(bad, 1000, 32, &features, &back).ok());
}

// `kf` encoded in the whole form and in `other`, decoded, with the whole form's parts.
struct TwoForms {
  size_t whole_bytes = 0, other_bytes = 0;
  KeyframeWireSize parts;
  Keyframe whole, other;
};
void EncodeBoth(const Keyframe& kf, const CodecOptions& other, TwoForms* out) {
  auto whole_bytes = Encode(Envelope{kProtocolVersion, 1, 1, kf}, CodecOptions{});
  auto other_bytes = Encode(Envelope{kProtocolVersion, 1, 1, kf}, other);
  ASSERT_TRUE(whole_bytes.ok() && other_bytes.ok());
  auto parts = MeasureKeyframe(1, kf, CodecOptions{});
  ASSERT_TRUE(parts.ok()) << parts.message();
  auto whole = Decode(*whole_bytes);
  auto decoded = Decode(*other_bytes);
  ASSERT_TRUE(whole.ok() && decoded.ok()) << whole.message() << decoded.message();
  out->whole_bytes = whole_bytes->size();
  out->other_bytes = other_bytes->size();
  out->parts = *parts;
  out->whole = std::get<Keyframe>(whole->payload);
  out->other = std::get<Keyframe>(decoded->payload);
}

// The mnode's form: no image, no depth, each feature's depth sigma as a receiver of the
// whole keyframe would have read it from the decoded depth; the sigma survives re-encoding
// (the mnode's state store) and the bytes are a fraction of the whole keyframe's.
TEST(KeyframeCodec, FeaturesOnlyCarriesTheDepthSigmaOfTheWholeForm) {
  Keyframe kf = testing::MakeTestKeyframe(1, 1, 640, 480, 300, DescriptorType::kSift);
  // Features at semi-dense pixels, their points at the pixels' depth (as the enode takes them).
  std::vector<cv::Point> depth_pixels;
  for (int y = 0; y < kf.inv_depth.rows; y += 3)
    for (int x = 0; x < kf.inv_depth.cols; x += 3)
      if (kf.inv_depth.at<float>(y, x) > 0.f) depth_pixels.push_back({x, y});
  ASSERT_GT(depth_pixels.size(), kf.features.size());
  const size_t step = depth_pixels.size() / kf.features.size();
  for (size_t i = 0; i < kf.features.size(); ++i) {
    const cv::Point p = depth_pixels[i * step];
    const float z = 1.f / kf.inv_depth.at<float>(p);
    kf.features[i].px = {static_cast<float>(p.x), static_cast<float>(p.y)};
    kf.features[i].point_in_kf = {0.1f * z, -0.2f * z, z};
  }
  CodecOptions slim_options;
  slim_options.depth.features_only = true;
  TwoForms forms;
  ASSERT_NO_FATAL_FAILURE(EncodeBoth(kf, slim_options, &forms));
  // Saves the image and the depth, costs a byte per feature.
  const KeyframeWireSize& parts = forms.parts;
  const size_t pixels = parts.image + parts.depth_mask + parts.depth_inv_depth + parts.depth_variance;
  ASSERT_GT(pixels, 5000u);
  EXPECT_LE(forms.other_bytes, forms.whole_bytes - pixels + kf.features.size() + 16)
      << forms.other_bytes << " of " << forms.whole_bytes << ", pixels " << pixels;
  const Keyframe& w = forms.whole;
  const Keyframe& f = forms.other;
  EXPECT_TRUE(f.image.empty());
  EXPECT_TRUE(f.inv_depth.empty());
  ASSERT_EQ(f.features.size(), w.features.size());
  EXPECT_EQ(cv::norm(f.descriptors, w.descriptors, cv::NORM_INF), 0.0);
  int with_sigma = 0;
  for (size_t i = 0; i < w.features.size(); ++i) {
    const double expected = FeatureDepthSigma(w, static_cast<int>(i));
    const double got = FeatureDepthSigma(f, static_cast<int>(i));
    if (expected > 0) ++with_sigma;
    // 255 log codes over the keyframe's range of sigma / z.
    EXPECT_NEAR(got, expected, 0.01 * expected) << "feature " << i;
  }
  EXPECT_GT(with_sigma, static_cast<int>(0.9 * w.features.size()));
  auto again = Encode(Envelope{kProtocolVersion, 1, 1, f}, CodecOptions{});
  ASSERT_TRUE(again.ok()) << again.message();
  auto back = Decode(*again);
  ASSERT_TRUE(back.ok()) << back.message();
  const Keyframe& b = std::get<Keyframe>(back->payload);
  ASSERT_EQ(b.features.size(), f.features.size());
  for (size_t i = 0; i < f.features.size(); ++i)
    EXPECT_NEAR(b.features[i].depth_sigma, f.features[i].depth_sigma,
                1e-5 * f.features[i].depth_sigma) << "feature " << i;
}

// The peers' form: image, depth and feature points as before, no descriptors.
TEST(KeyframeCodec, WithoutDescriptorsKeepsPixelsAndPoints) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 1, 320, 240, 200, DescriptorType::kSift);
  CodecOptions peer;
  peer.depth.without_descriptors = true;
  TwoForms forms;
  ASSERT_NO_FATAL_FAILURE(EncodeBoth(kf, peer, &forms));
  EXPECT_LE(forms.other_bytes, forms.whole_bytes - forms.parts.descriptors + 16);
  const Keyframe& a = forms.whole;
  const Keyframe& b = forms.other;
  EXPECT_EQ(b.descriptor_type, DescriptorType::kNone);
  EXPECT_TRUE(b.descriptors.empty());
  ASSERT_EQ(b.features.size(), a.features.size());
  for (size_t i = 0; i < a.features.size(); ++i) {
    EXPECT_EQ(b.features[i].px, a.features[i].px);
    EXPECT_EQ(b.features[i].point_in_kf, a.features[i].point_in_kf);
  }
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.inv_depth, b.inv_depth, cv::NORM_INF), 0.0);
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
