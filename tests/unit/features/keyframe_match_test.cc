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

TEST_F(KeyframeMatchTest, FeatureDepthSigmaFollowsTheVarianceAtTheFeature) {
  ASSERT_FALSE(a_.features.empty());
  const Feature& f = a_.features[0];
  const int u = static_cast<int>(std::lround(f.px.x())), v = static_cast<int>(std::lround(f.px.y()));
  const float d = static_cast<float>(1.0 / f.point_in_kf.z());
  // Only the feature's own pixel has depth: sigma_z = z^2 sqrt(variance).
  a_.inv_depth.setTo(0.f);
  a_.variance.setTo(0.f);
  a_.inv_depth.at<float>(v, u) = d;
  a_.variance.at<float>(v, u) = 1e-4f;
  const double z = f.point_in_kf.z();
  EXPECT_NEAR(FeatureDepthSigma(a_, 0), z * z * 1e-2, 1e-6 * z * z);
  // A neighbour at another depth does not count while the matching pixel is there.
  a_.inv_depth.at<float>(v, u + 1) = 2.f * d;
  a_.variance.at<float>(v, u + 1) = 1.f;
  EXPECT_NEAR(FeatureDepthSigma(a_, 0), z * z * 1e-2, 1e-6 * z * z);
  // No depth near the feature, or no such feature: unknown.
  a_.inv_depth.setTo(0.f);
  EXPECT_EQ(FeatureDepthSigma(a_, 0), 0.0);
  EXPECT_EQ(FeatureDepthSigma(a_, -1), 0.0);
  EXPECT_EQ(FeatureDepthSigma(a_, static_cast<int>(a_.features.size())), 0.0);
}


// MatchDescriptorsBothWays must give exactly what the two MatchDescriptors calls give (the
// constraint search relies on it for bit-identical results), ties included.
void ExpectSameMatches(const std::vector<FeatureMatch>& got, const std::vector<FeatureMatch>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].query, want[i].query) << i;
    EXPECT_EQ(got[i].train, want[i].train) << i;
    EXPECT_EQ(got[i].distance, want[i].distance) << i;  // bitwise: same kernel
  }
}

void ExpectBothWaysEqualsTwoCalls(const cv::Mat& q, const cv::Mat& t, DescriptorType type,
                                  const MatchOptions& mo) {
  const Result<BidirectionalMatches> both = MatchDescriptorsBothWays(q, t, type, mo);
  const Result<std::vector<FeatureMatch>> qt = MatchDescriptors(q, t, type, mo);
  const Result<std::vector<FeatureMatch>> tq = MatchDescriptors(t, q, type, mo);
  ASSERT_TRUE(both.ok() && qt.ok() && tq.ok());
  ExpectSameMatches(both->query_to_train, *qt);
  ExpectSameMatches(both->train_to_query, *tq);
}

TEST_F(KeyframeMatchTest, BothWaysMatchingEqualsTwoCalls) {
  for (bool mutual : {true, false})
    for (double max_distance : {0.0, 250.0}) {
      MatchOptions mo;
      mo.mutual = mutual;
      mo.max_distance = max_distance;
      ExpectBothWaysEqualsTwoCalls(a_.descriptors, b_.descriptors, DescriptorType::kSift, mo);
    }
  // Ties and duplicates: rows repeated, few distinct values.
  cv::RNG rng(7);
  cv::Mat q8(60, 128, CV_8U), t8(45, 128, CV_8U);
  rng.fill(q8, cv::RNG::UNIFORM, 0, 3);
  rng.fill(t8, cv::RNG::UNIFORM, 0, 3);
  q8.row(0).copyTo(q8.row(5));
  t8.row(3).copyTo(t8.row(9));
  q8.row(1).copyTo(t8.row(2));
  q8.row(1).copyTo(t8.row(4));
  cv::Mat q, t;
  q8.convertTo(q, CV_32F);
  t8.convertTo(t, CV_32F);
  for (bool mutual : {true, false}) {
    MatchOptions mo;
    mo.mutual = mutual;
    mo.ratio = 1.0;
    ExpectBothWaysEqualsTwoCalls(q, t, DescriptorType::kSift, mo);
    ExpectBothWaysEqualsTwoCalls(t.rowRange(0, 1), q, DescriptorType::kSift, mo);
  }
  cv::Mat qo(80, 32, CV_8U), to(70, 32, CV_8U);
  rng.fill(qo, cv::RNG::UNIFORM, 0, 256);
  rng.fill(to, cv::RNG::UNIFORM, 0, 256);
  qo.row(2).copyTo(to.row(6));
  qo.row(2).copyTo(to.row(8));
  for (bool mutual : {true, false}) {
    MatchOptions mo;
    mo.mutual = mutual;
    ExpectBothWaysEqualsTwoCalls(qo, to, DescriptorType::kOrb, mo);
  }
}

}  // namespace
}  // namespace dslam::common
