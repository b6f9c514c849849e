// The overlap recall benchmark (tools/experiment/recall_benchmark.h) on a small set: its
// pairs have the geometry they claim, near-identical viewpoints are recognised, disjoint
// pairs are not, and the run is deterministic.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "common/geometry/sim3.h"
#include "experiment/recall_benchmark.h"

namespace dslam::tools {
namespace {

RecallBenchmarkOptions SmallOptions() {
  RecallBenchmarkOptions o;
  o.shared_pairs = 40;
  o.disjoint_pairs = 40;
  o.threads = 2;
  o.seed = 3;
  return o;
}

class OverlapRecallBenchmarkTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto r = RunRecallBenchmark(SmallOptions());
    ASSERT_TRUE(r.ok()) << r.message();
    result_ = new RecallBenchmarkResult(std::move(*r));
  }
  static void TearDownTestSuite() {
    delete result_;
    result_ = nullptr;
  }
  static RecallBenchmarkResult* result_;
};
RecallBenchmarkResult* OverlapRecallBenchmarkTest::result_ = nullptr;

TEST(RecallBinTest, EdgesBelongToTheUpperBinExceptTheLast) {
  EXPECT_EQ(RecallBin(kRecallAngleEdgesDeg, 0.0), 0);
  EXPECT_EQ(RecallBin(kRecallAngleEdgesDeg, 15.0), 1);
  EXPECT_EQ(RecallBin(kRecallAngleEdgesDeg, 90.0), 4);
  EXPECT_EQ(RecallBin(kRecallAngleEdgesDeg, 90.5), -1);
  EXPECT_EQ(RecallBin(kRecallRatioEdges, 0.49), -1);
  EXPECT_EQ(RecallBin(kRecallRatioEdges, 1.0), 1);
}

TEST_F(OverlapRecallBenchmarkTest, SharedPairsHaveTheAngleRollAndRatioTheyClaim) {
  int shared = 0;
  for (const RecallPair& p : result_->pairs) {
    if (p.kind != PairKind::kShared) continue;
    ++shared;
    const RecallView& a = result_->views[p.view_a];
    const RecallView& b = result_->views[p.view_b];
    ASSERT_EQ(a.scene, b.scene);
    const Eigen::Matrix3d ra = a.world_from_cam.rotation.toRotationMatrix();
    const Eigen::Matrix3d rb = b.world_from_cam.rotation.toRotationMatrix();
    const double angle = std::acos(std::clamp(ra.col(2).dot(rb.col(2)), -1.0, 1.0)) * 180 / M_PI;
    EXPECT_NEAR(angle, p.angle_deg, 1e-6);
    EXPECT_NEAR(b.distance_m / a.distance_m, p.distance_ratio, 1e-9);
    // Roll: what is left after the smallest rotation that turns a's axis onto b's.
    const Eigen::Matrix3d transport =
        Eigen::Quaterniond::FromTwoVectors(ra.col(2), rb.col(2)).toRotationMatrix();
    const Eigen::AngleAxisd roll(ra.transpose() * transport.transpose() * rb);
    EXPECT_NEAR(roll.angle() * 180 / M_PI, p.roll_deg, 1e-5);
    if (roll.angle() > 1e-3) {
      EXPECT_NEAR(std::abs(roll.axis().z()), 1.0, 1e-6);
    }
    // Both cameras look at their targets, and the targets lie on the table top.
    for (const RecallView* v : {&a, &b}) {
      const Eigen::Vector3d centre = v->world_from_cam.translation;
      const Eigen::Vector3d axis = v->world_from_cam.rotation.toRotationMatrix().col(2);
      EXPECT_NEAR((centre + v->distance_m * axis - v->target).norm(), 0.0, 1e-9);
      EXPECT_EQ(v->target.z(), 0.0);
    }
    EXPECT_GE(p.shared_ab, 0.0);
    EXPECT_LE(p.shared_ab, 1.0);
    EXPECT_GE(p.shared_ba, 0.0);
    EXPECT_LE(p.shared_ba, 1.0);
    EXPECT_GT(p.Shared(), 0.0);
  }
  EXPECT_EQ(shared, 40);
}

TEST_F(OverlapRecallBenchmarkTest, NearIdenticalViewpointsWithLargeOverlapAreRecognised) {
  int pairs = 0, detected = 0;
  for (const RecallPair& p : result_->pairs) {
    if (p.kind != PairKind::kShared || p.angle_deg > 15.0 || p.Shared() < 0.5) continue;
    ++pairs;
    if (!p.detected) continue;
    ++detected;
    EXPECT_LT(p.rotation_error_deg, 2.0) << "pair " << p.view_a << "-" << p.view_b;
    EXPECT_LT(p.translation_error_rel, 0.02) << "pair " << p.view_a << "-" << p.view_b;
    EXPECT_GT(p.inliers, 10);
  }
  ASSERT_GE(pairs, 5);
  EXPECT_GE(detected, pairs * 8 / 10) << detected << " of " << pairs;
}

TEST_F(OverlapRecallBenchmarkTest, DisjointPairsAreNeverAnOverlap) {
  const RecallTable t = TabulateRecall(*result_, 0.3);
  EXPECT_EQ(t.disjoint_other_scene.pairs, 40);
  EXPECT_EQ(t.disjoint_same_scene.pairs, 40);
  EXPECT_EQ(t.disjoint_other_scene.detected, 0);
  EXPECT_EQ(t.disjoint_same_scene.detected, 0);
  for (const RecallPair& p : result_->pairs) {
    if (p.kind == PairKind::kDisjointOtherScene) {
      EXPECT_NE(result_->views[p.view_a].scene, result_->views[p.view_b].scene);
    } else if (p.kind == PairKind::kDisjointSameScene) {
      EXPECT_EQ(result_->views[p.view_a].scene, result_->views[p.view_b].scene);
    }
  }
}

TEST_F(OverlapRecallBenchmarkTest, KeyframesAreWhatTheMnodeReceives) {
  for (const RecallView& v : result_->views) {
    EXPECT_GT(v.features, 20);
    EXPECT_LE(v.features, common::DepthCodecOptions().max_features);  // the wire's cap
    EXPECT_GT(v.wire_bytes, 1000u);
  }
}

TEST(OverlapRecallBenchmarkDeterminismTest, SameSeedSameDecisions) {
  RecallBenchmarkOptions o;
  o.shared_pairs = 6;
  o.disjoint_pairs = 2;
  o.threads = 2;
  auto first = RunRecallBenchmark(o);
  auto second = RunRecallBenchmark(o);
  ASSERT_TRUE(first.ok() && second.ok());
  ASSERT_EQ(first->pairs.size(), second->pairs.size());
  for (size_t i = 0; i < first->pairs.size(); ++i) {
    EXPECT_EQ(first->pairs[i].view_a, second->pairs[i].view_a);
    EXPECT_EQ(first->pairs[i].view_b, second->pairs[i].view_b);
    EXPECT_EQ(first->pairs[i].detected, second->pairs[i].detected);
    EXPECT_EQ(first->pairs[i].inliers, second->pairs[i].inliers);
    EXPECT_EQ(first->pairs[i].shared_ab, second->pairs[i].shared_ab);
  }
}

// Two sequences on one path (S01-A-0 and its 20 deg rolled twin) share most of their
// views at equal times: the mnode finds those pairs with the right transform, and every
// pair's true matches are a part of its ratio-test matches.
common::Result<std::vector<SequencePairRow>> PairsAlong(const std::string& a, const std::string& b,
                                                        double seconds) {
  SequencePairOptions sp;
  sp.sequence_a = a;
  sp.sequence_b = b;
  sp.seconds = seconds;
  sp.step_s = 1.0;
  RecallBenchmarkOptions o;
  o.threads = 2;
  return RunSequencePairs(sp, o);
}

TEST(SequencePairsTest, TwinSequencesOverlapAtEqualTimes) {
  auto rows = PairsAlong("S01-A-0", "S01-A-P20", 2.0);
  ASSERT_TRUE(rows.ok()) << rows.message();
  int equal_times = 0;
  for (const SequencePairRow& r : *rows) {
    EXPECT_LE(r.true_matches, r.ratio_matches);
    EXPECT_GT(r.decision.Shared(), 0.0);
    if (r.t_a != r.t_b) continue;
    ++equal_times;
    EXPECT_GT(r.decision.Shared(), 0.8) << "t = " << r.t_a;
    EXPECT_GT(r.true_matches, 100) << "t = " << r.t_a;
    ASSERT_TRUE(r.decision.detected) << "t = " << r.t_a;
    EXPECT_LT(r.decision.rotation_error_deg, 0.5) << "t = " << r.t_a;
    EXPECT_LT(r.decision.translation_error_rel, 0.005) << "t = " << r.t_a;
  }
  EXPECT_EQ(equal_times, 3);
}

// S01-B-0 and S01-C-0 (the pair of check 11) start where their views meet and part: over
// their first 10 s no two views share more than a band of about a tenth of the image.
TEST(SequencePairsTest, PathsBAndCShareOnlyABandOfTheirViews) {
  auto rows = PairsAlong("S01-B-0", "S01-C-0", 10.0);
  ASSERT_TRUE(rows.ok()) << rows.message();
  ASSERT_FALSE(rows->empty());
  double most = 0.0;
  for (const SequencePairRow& r : *rows) most = std::max(most, r.decision.Shared());
  EXPECT_GT(most, 0.05);
  EXPECT_LT(most, 0.12);
}

TEST(SequencePairsTest, RejectsUnknownSequencesAndBadSteps) {
  SequencePairOptions sp;
  sp.sequence_a = "S01-A-0";
  sp.sequence_b = "S01-Z-9";
  EXPECT_FALSE(RunSequencePairs(sp, RecallBenchmarkOptions()).ok());
  sp.sequence_b = "S01-B-0";
  sp.step_s = 0.0;
  EXPECT_FALSE(RunSequencePairs(sp, RecallBenchmarkOptions()).ok());
}

}  // namespace
}  // namespace dslam::tools
