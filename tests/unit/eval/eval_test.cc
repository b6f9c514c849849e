#include <gtest/gtest.h>
#include <cmath>
#include <random>

#include "common/eval/trajectory_eval.h"

namespace dslam::common {
namespace {

Trajectory Line(int n, double step) {
  Trajectory t;
  for (int i = 0; i < n; ++i)
    t.push_back({i * 0.1, Rigid3d(Eigen::Quaterniond::Identity(),
                                  Eigen::Vector3d(i * step, 0.1 * (i % 3), 0.05 * i * i))});
  return t;
}

TEST(Associate, MatchesNearestWithinTolerance) {
  Trajectory gt = Line(10, 1.0), est = Line(10, 1.0);
  for (auto& p : est) p.timestamp_s += 0.004;
  est.push_back({5.0, Rigid3d()});  // no ground truth near t = 5
  const auto pairs = Associate(gt, est, 0.01);
  ASSERT_EQ(pairs.size(), 10u);
  EXPECT_TRUE(pairs[3].gt.translation.isApprox(gt[3].world_from_cam.translation));
}

TEST(Ate, HandComputedOffsetWithoutAlignment) {
  // Every estimate is 0.3 m off along x and 0.4 along y: each error is 0.5 m.
  Trajectory gt = Line(6, 1.0), est = gt;
  for (auto& p : est) p.world_from_cam.translation += Eigen::Vector3d(0.3, 0.4, 0.0);
  auto ate = ComputeAte(Associate(gt, est, 0.01), Alignment::kNone);
  ASSERT_TRUE(ate.ok());
  EXPECT_NEAR(ate->stats.rmse, 0.5, 1e-12);
  EXPECT_NEAR(ate->stats.std, 0.0, 1e-9);
  // SE(3) alignment removes a constant offset.
  auto aligned = ComputeAte(Associate(gt, est, 0.01), Alignment::kSe3);
  ASSERT_TRUE(aligned.ok());
  EXPECT_LT(aligned->stats.rmse, 1e-9);
}

TEST(Ate, Sim3AlignmentRemovesScaleRotationAndTranslation) {
  Trajectory gt = Line(20, 0.7), est;
  const Sim3d est_from_gt(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                          Eigen::Vector3d(4, -1, 2), 0.37);
  for (const auto& p : gt) {
    const Sim3d e = est_from_gt * Sim3d(p.world_from_cam);
    est.push_back({p.timestamp_s, Rigid3d(e.rotation, e.translation)});
  }
  auto se3 = ComputeAte(Associate(gt, est, 0.01), Alignment::kSe3);
  auto sim3 = ComputeAte(Associate(gt, est, 0.01), Alignment::kSim3);
  ASSERT_TRUE(se3.ok() && sim3.ok());
  EXPECT_GT(se3->stats.rmse, 0.1);
  EXPECT_LT(sim3->stats.rmse, 1e-9);
  EXPECT_NEAR(sim3->gt_from_est.scale, 1.0 / 0.37, 1e-9);
}

TEST(Ate, KnownErrorsGiveKnownStatistics) {
  // Errors 1, 2, 3, 4 m along z: rmse sqrt(7.5), mean 2.5, median 2.5, min 1, max 4.
  Trajectory gt = Line(4, 1.0), est = gt;
  for (int i = 0; i < 4; ++i) est[i].world_from_cam.translation.z() += i + 1;
  auto ate = ComputeAte(Associate(gt, est, 0.01), Alignment::kNone);
  ASSERT_TRUE(ate.ok());
  EXPECT_NEAR(ate->stats.rmse, std::sqrt(7.5), 1e-12);
  EXPECT_NEAR(ate->stats.mean, 2.5, 1e-12);
  EXPECT_NEAR(ate->stats.median, 2.5, 1e-12);
  EXPECT_NEAR(ate->stats.std, std::sqrt(1.25), 1e-12);
  EXPECT_DOUBLE_EQ(ate->stats.min, 1.0);
  EXPECT_DOUBLE_EQ(ate->stats.max, 4.0);
  EXPECT_EQ(ate->stats.matched, 4);
}

TEST(Rpe, ZeroForExactAndKnownForAStepError) {
  Trajectory gt = Line(10, 1.0), est = gt;
  auto exact = ComputeRpe(Associate(gt, est, 0.01), 1, Alignment::kNone);
  ASSERT_TRUE(exact.ok());
  EXPECT_LT(exact->translation.max, 1e-12);
  // Pose 5 onwards shifted by 0.2 m in x: exactly one relative step has 0.2 m error.
  for (size_t i = 5; i < est.size(); ++i) est[i].world_from_cam.translation.x() += 0.2;
  auto step = ComputeRpe(Associate(gt, est, 0.01), 1, Alignment::kNone);
  ASSERT_TRUE(step.ok());
  EXPECT_NEAR(step->translation.max, 0.2, 1e-12);
  EXPECT_NEAR(step->translation.median, 0.0, 1e-12);
}

// A drive along a curve (a quarter circle of 20 m radius, 1 m steps) and an estimate in
// another frame and scale whose steps grow by `growth` from the middle on.
Trajectory Curve(double growth, const Sim3d& est_from_world) {
  Trajectory t;
  Eigen::Vector3d c(0, 0, 0), previous_true(20, 0, 0);
  for (int i = 0; i <= 31; ++i) {
    const double a = i / 20.0;
    const Eigen::Vector3d p(20 * std::cos(a), 20 * std::sin(a), 0.0);
    if (i > 0) c += (i > 15 ? growth : 1.0) * (p - previous_true);
    else c = p;
    previous_true = p;
    const Sim3d e = est_from_world * Sim3d(Rigid3d(Eigen::Quaterniond::Identity(), c));
    t.push_back({i * 0.1, Rigid3d(e.rotation, e.translation)});
  }
  return t;
}

TEST(ScaleProfile, OneEverywhereForAConsistentScaleAndTheGrowthWhereItGrows) {
  const Sim3d est_from_world(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized())),
                             Eigen::Vector3d(1, -2, 3), 0.25);
  const Trajectory gt = Curve(1.0, Sim3d());
  // The same path in another frame and scale: 1 on every segment.
  auto same = ComputeScaleProfile(Associate(gt, Curve(1.0, est_from_world), 0.01), 5.0, Alignment::kSim3);
  ASSERT_TRUE(same.ok()) << same.message();
  ASSERT_GE(same->size(), 5u);
  for (const ScaleSegment& g : *same) {
    EXPECT_NEAR(g.ratio, 1.0, 1e-9);
    EXPECT_GE(g.last, g.first + 1);
  }
  // Steps 1.2x longer from the middle on: the later segments are 1.2x the earlier ones
  // (whatever one alignment's scale makes of both).
  auto grown = ComputeScaleProfile(Associate(gt, Curve(1.2, est_from_world), 0.01), 5.0, Alignment::kSim3);
  ASSERT_TRUE(grown.ok()) << grown.message();
  const ScaleSegment& first = grown->front();
  const ScaleSegment& last = grown->back();
  ASSERT_LE(first.last, 15);
  ASSERT_GE(last.first, 15);
  EXPECT_NEAR(last.ratio / first.ratio, 1.2, 1e-9);
  // Segments follow each other along the pairs.
  for (size_t i = 1; i < grown->size(); ++i) EXPECT_EQ((*grown)[i].first, (*grown)[i - 1].last);
  EXPECT_FALSE(ComputeScaleProfile(Associate(gt, gt, 0.01), 0.0, Alignment::kSim3).ok());
}

TEST(Ate, ErrorsOnEmptyOrTooFew) {
  EXPECT_FALSE(ComputeAte({}, Alignment::kNone).ok());
  Trajectory gt = Line(2, 1.0);
  EXPECT_FALSE(ComputeAte(Associate(gt, gt, 0.01), Alignment::kSim3).ok());
}

}  // namespace
}  // namespace dslam::common

#include "common/eval/merge_eval.h"

namespace dslam::common {
namespace {

TEST(MergeEval, PerfectMergeScoresZeroAndAKnownErrorIsMeasured) {
  // Two nodes whose maps relate to the world by known similarities.
  const Sim3d world_from_i(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                           Eigen::Vector3d(1, 2, 3), 2.0);
  const Sim3d world_from_j(Eigen::Quaterniond(Eigen::AngleAxisd(-0.8, Eigen::Vector3d::UnitX())),
                           Eigen::Vector3d(-1, 0, 4), 0.5);
  Trajectory gt_i = Line(10, 0.3), gt_j = Line(10, -0.2), est_i, est_j;
  for (const auto& p : gt_i) {
    const Sim3d e = world_from_i.Inverse() * Sim3d(p.world_from_cam);
    est_i.push_back({p.timestamp_s, Rigid3d(e.rotation, e.translation)});
  }
  for (const auto& p : gt_j) {
    const Sim3d e = world_from_j.Inverse() * Sim3d(p.world_from_cam);
    est_j.push_back({p.timestamp_s, Rigid3d(e.rotation, e.translation)});
  }
  const Sim3d truth = world_from_j.Inverse() * world_from_i;  // map_j_from_map_i
  const Eigen::Vector3d c(0.5, 0.5, 1.0);
  auto perfect = ScoreMerge(gt_i, est_i, gt_j, est_j, truth, c);
  ASSERT_TRUE(perfect.ok()) << perfect.message();
  EXPECT_LT(perfect->rotation_deg, 1e-6);
  EXPECT_LT(perfect->translation_m, 1e-9);
  EXPECT_LT(perfect->scale, 1e-9);

  // A merge off by 2 degrees about the world's z axis through the origin.
  const Sim3d world_err(Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d::Zero(), 1.0);
  const Sim3d off = world_from_j.Inverse() * world_err * world_from_i;
  auto bad = ScoreMerge(gt_i, est_i, gt_j, est_j, off, c);
  ASSERT_TRUE(bad.ok());
  EXPECT_NEAR(bad->rotation_deg, 2.0, 1e-6);
  EXPECT_NEAR(bad->translation_m, (world_err * c - c).norm(), 1e-9);
}

// A car's straight drive: the keyframe centres spread millimetres across the road, 20 m
// along it, and the estimate carries centimetre noise. Aligning the centres alone leaves
// the roll about the road to that noise; the keyframes' orientations fix it, so a perfect
// merge scores near zero however each map's frame is rolled.
TEST(MergeEval, StraightPathsAreAlignedByTheirOrientationsToo) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  auto drive = [](double x0, double t0) {
    Trajectory t;
    // Camera looks along +x (its z axis), y down.
    const Eigen::Quaterniond look(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
    for (int i = 0; i < 15; ++i)
      t.push_back({t0 + i * 0.1, Rigid3d(look, Eigen::Vector3d(x0 + 1.5 * i, 0.001 * (i % 2), 1.6))});
    return t;
  };
  const Trajectory gt_i = drive(0.0, 0.0), gt_j = drive(12.0, 10.0);
  const Sim3d world_from_i(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                           Eigen::Vector3d(3, -1, 2), 4.0);
  const Sim3d world_from_j(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0, 1, 1).normalized())),
                           Eigen::Vector3d(-2, 5, 0), 0.3);
  auto estimate = [&](const Trajectory& gt, const Sim3d& world_from_map) {
    Trajectory est;
    for (const auto& p : gt) {
      const Eigen::Vector3d c = p.world_from_cam.translation + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      const Sim3d e = world_from_map.Inverse() * Sim3d(Rigid3d(p.world_from_cam.rotation, c));
      est.push_back({p.timestamp_s, Rigid3d(e.rotation, e.translation)});
    }
    return est;
  };
  const Trajectory est_i = estimate(gt_i, world_from_i), est_j = estimate(gt_j, world_from_j);
  const Sim3d truth = world_from_j.Inverse() * world_from_i;
  const Eigen::Vector3d c(10.0, 0.0, 1.6);
  auto score = ScoreMerge(gt_i, est_i, gt_j, est_j, truth, c);
  ASSERT_TRUE(score.ok()) << score.message();
  EXPECT_LT(score->rotation_deg, 0.2);
  EXPECT_LT(score->translation_m, 0.05);
  EXPECT_LT(score->scale, 0.01);
}

}  // namespace
}  // namespace dslam::common
