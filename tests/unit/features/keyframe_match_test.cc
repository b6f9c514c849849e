#include "common/features/keyframe_match.h"

#include <gtest/gtest.h>

#include "common/features/feature_extraction.h"
#include "textured_scene.h"

namespace dslam::common {
namespace {

class KeyframeMatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_ = test::TestCamera();
    plane_ = test::MakePlane(21);
    cam_a_ = test::LookAtPlane(0.0, 0.0, 2.0, 0.0, 0.15);
    cam_b_ = test::LookAtPlane(0.25, -0.1, 1.7, 0.35, -0.1);
    a_ = test::MakeKeyframe({1, 0}, plane_, camera_, cam_a_, 1.0);
    b_ = test::MakeKeyframe({1, 1}, plane_, camera_, cam_b_, 2.5);  // other depth unit
    ASSERT_TRUE(ExtractKeyframeFeatures({}, &a_).ok());
    ASSERT_TRUE(ExtractKeyframeFeatures({}, &b_).ok());
  }
  // Expected b_from_a: (kf b <- cam b) * (cam b <- world) * (world <- cam a) * (cam a <- kf a).
  Sim3d Expected() const { return b_.map_from_kf.Inverse() * a_.map_from_kf; }

  PinholeCamera camera_;
  test::TexturedPlane plane_;
  Rigid3d cam_a_, cam_b_;
  Keyframe a_, b_;
};

TEST_F(KeyframeMatchTest, BidirectionalRecoversRelativeSim3AcrossDepthUnits) {
  const Result<KeyframeSim3> r = EstimateKeyframeSim3Bidirectional(a_, b_, {});
  ASSERT_TRUE(r.ok()) << r.message();
  const Sim3d err = r->b_from_a * Expected().Inverse();
  EXPECT_GE(r->inlier_pairs.size(), 40u);
  EXPECT_LT(RotationAngle(err.rotation) * 180 / M_PI, 0.5);
  EXPECT_NEAR(r->b_from_a.scale, Expected().scale, 0.02 * Expected().scale);
  EXPECT_LT((r->b_from_a.translation - Expected().translation).norm(),
            0.02 * MedianFeatureDepth(b_));
  EXPECT_EQ(r->inlier_points_a.size(), r->inlier_pairs.size());
  for (size_t i = 0; i < r->inlier_pairs.size(); ++i)
    EXPECT_LT((r->b_from_a * r->inlier_points_a[i] - r->inlier_points_b[i]).norm(),
              RansacSim3Options{}.relative_threshold * r->inlier_points_b[i].norm());
}

TEST_F(KeyframeMatchTest, UnrelatedKeyframesFail) {
  Keyframe c = test::MakeKeyframe({1, 2}, test::MakePlane(77), camera_, cam_b_);
  ASSERT_TRUE(ExtractKeyframeFeatures({}, &c).ok());
  EXPECT_FALSE(EstimateKeyframeSim3Bidirectional(a_, c, {}).ok());
}

TEST_F(KeyframeMatchTest, DescriptorMatchingRatioAndMutual) {
  MatchOptions mo;
  const Result<std::vector<FeatureMatch>> m =
      MatchDescriptors(a_.descriptors, b_.descriptors, DescriptorType::kSift, mo);
  ASSERT_TRUE(m.ok());
  ASSERT_GE(m->size(), 40u);
  std::vector<bool> used(b_.features.size(), false);
  for (const FeatureMatch& x : *m) {
    EXPECT_FALSE(used[x.train]) << "mutual matches are one-to-one";
    used[x.train] = true;
  }
  EXPECT_FALSE(MatchDescriptors(a_.descriptors, cv::Mat::zeros(3, 32, CV_8U),
                                DescriptorType::kSift, mo).ok());
}

}  // namespace
}  // namespace dslam::common
