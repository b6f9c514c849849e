#include "common/features/feature_extraction.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/features/descriptor_matching.h"
#include "textured_scene.h"

namespace dslam::common {
namespace {

class FeatureExtractionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_ = test::TestCamera();
    cam_from_world_ = test::LookAtPlane(0.1, -0.05, 2.0, 0.3, 0.2);
    view_ = test::RenderPlane(test::MakePlane(7), camera_, cam_from_world_);
    // Left half of the image: depth present but not confident (V >= T * D).
    for (int v = 0; v < view_.variance.rows; ++v)
      for (int u = 0; u < view_.variance.cols / 2; ++u)
        if (view_.inv_depth.at<float>(v, u) > 0.f) view_.variance.at<float>(v, u) = 1.f;
  }

  PinholeCamera camera_;
  Rigid3d cam_from_world_;
  test::RenderedView view_;
};

TEST_F(FeatureExtractionTest, FeaturesOnlyAtConfidentPixelsWithConsistentPoints) {
  FeatureExtractionOptions options;
  options.max_features = 250;
  options.search_radius_px = 2;
  const Result<ExtractedFeatures> r =
      ExtractFeatures(view_.image, view_.inv_depth, view_.variance, camera_, options);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_GE(r->features.size(), 100u);
  EXPECT_LE(r->features.size(), 250u);
  EXPECT_EQ(r->descriptors.rows, static_cast<int>(r->features.size()));
  EXPECT_EQ(r->descriptors.cols, 128);
  EXPECT_EQ(r->descriptors.type(), CV_32F);
  EXPECT_EQ(r->type, DescriptorType::kSift);

  for (const Feature& f : r->features) {
    // Never where only unconfident depth is nearby.
    EXPECT_GE(f.px.x(), camera_.width / 2 - options.search_radius_px - 0.5f);
    // A confident depth pixel lies within the search radius.
    bool confident_nearby = false;
    const int u0 = std::lround(f.px.x()), v0 = std::lround(f.px.y());
    for (int v = v0 - 2; v <= v0 + 2; ++v)
      for (int u = u0 - 2; u <= u0 + 2; ++u) {
        const float d = view_.inv_depth.at<float>(v, u);
        confident_nearby |= d > 0.f && view_.variance.at<float>(v, u) < options.confidence_t * d;
      }
    EXPECT_TRUE(confident_nearby) << f.px.transpose();
    // The 3D point projects onto the keypoint and has the plane's depth (to the depth
    // change over the 2 px search radius, well under 1% here).
    const Eigen::Vector3d p = f.point_in_kf.cast<double>();
    ASSERT_GT(p.z(), 0.0);
    EXPECT_LT((camera_.Project(p) - f.px.cast<double>()).norm(), 1e-3);
    const double true_depth = 1.0 / test::PlaneInvDepth(camera_, cam_from_world_,
                                                        f.px.cast<double>());
    EXPECT_NEAR(p.z(), true_depth, 0.01 * true_depth);
  }
}

TEST_F(FeatureExtractionTest, HalvedImageGivesFeaturesInFullImagePixels) {
  FeatureExtractionOptions full;
  full.max_features = 300;
  FeatureExtractionOptions half = full;
  half.max_width = camera_.width / 2;  // detected on the image halved once
  const Result<ExtractedFeatures> a = DetectAndDescribe(view_.image, full);
  const Result<ExtractedFeatures> b = DetectAndDescribe(view_.image, half);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_GE(b->features.size(), 50u);
  // A keypoint found on the halved image whose descriptor clearly matches one found on the
  // full image (mutual nearest, ratio test) sits where that one is, in full-image pixels.
  MatchOptions match;
  match.ratio = 0.7;
  const Result<std::vector<FeatureMatch>> m =
      MatchDescriptors(b->descriptors, a->descriptors, DescriptorType::kSift, match);
  ASSERT_TRUE(m.ok()) << m.message();
  const int pairs = static_cast<int>(m->size());
  int close = 0;
  for (const FeatureMatch& fm : *m) {
    close += (b->features[fm.query].px - a->features[fm.train].px).norm() < 2.f;
    EXPECT_GT(b->features[fm.query].size, 2.f * 1.6f) << "sizes are in full-image pixels too";
  }
  EXPECT_GE(pairs, 20);
  EXPECT_GE(close, 0.9 * pairs) << close << " of " << pairs << " matched keypoints within 2 px";
  for (const Feature& f : b->features) {
    EXPECT_GE(f.px.x(), full.border_px);
    EXPECT_LT(f.px.x(), camera_.width - full.border_px);
  }
}

TEST_F(FeatureExtractionTest, NoConfidentDepthNoFeatures) {
  const cv::Mat variance = cv::Mat::ones(view_.variance.size(), CV_32F);
  const Result<ExtractedFeatures> r =
      ExtractFeatures(view_.image, view_.inv_depth, variance, camera_, {});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->features.empty());
  EXPECT_EQ(r->descriptors.rows, 0);
}

TEST_F(FeatureExtractionTest, FillsKeyframeWithOrb) {
  Keyframe kf;
  kf.id = {1, 3};
  kf.camera = camera_;
  kf.image = view_.image;
  kf.inv_depth = view_.inv_depth;
  kf.variance = view_.variance;
  FeatureExtractionOptions options;
  options.type = DescriptorType::kOrb;
  options.max_features = 200;
  ASSERT_TRUE(ExtractKeyframeFeatures(options, &kf).ok());
  EXPECT_EQ(kf.descriptor_type, DescriptorType::kOrb);
  ASSERT_GE(kf.features.size(), 50u);
  EXPECT_LE(kf.features.size(), 200u);
  EXPECT_EQ(kf.descriptors.rows, static_cast<int>(kf.features.size()));
  EXPECT_EQ(kf.descriptors.cols, 32);
  EXPECT_EQ(kf.descriptors.type(), CV_8U);
  for (const Feature& f : kf.features) EXPECT_GE(f.px.x(), camera_.width / 2 - 2.5f);
}

TEST_F(FeatureExtractionTest, RejectsBadInputs) {
  FeatureExtractionOptions bad;
  bad.max_features = 0;
  EXPECT_FALSE(bad.Check().ok());
  bad = {};
  bad.confidence_t = -1;
  EXPECT_FALSE(bad.Check().ok());
  bad = {};
  bad.max_width = 10;
  EXPECT_FALSE(bad.Check().ok());
  EXPECT_TRUE(FeatureExtractionOptions{}.Check().ok());
  const cv::Mat wrong_size = cv::Mat::zeros(10, 10, CV_32F);
  EXPECT_FALSE(ExtractFeatures(view_.image, wrong_size, wrong_size, camera_, {}).ok());
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{view_.image, view_.image, view_.image}, colour);
  EXPECT_FALSE(ExtractFeatures(colour, view_.inv_depth, view_.variance, camera_, {}).ok());
}

}  // namespace
}  // namespace dslam::common
