#include "common/eval/edge_consistency.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace dslam::common {
namespace {

// Keyframes 0..n-1 of node 1 at t = i, turning and moving; odometry edges i -> i + 1 and a
// revisit edge i -> i - 5 every third keyframe, each measurement the true relative pose with
// a rotation error drawn from `true_sigma` (radians, per axis), its information claiming
// `claimed_sigma`.
struct Scene {
  PoseGraph graph;
  std::map<KeyframeId, double> times;
  Trajectory gt;
};

Scene MakeScene(int n, double true_sigma, double claimed_sigma, unsigned seed) {
  Scene s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, true_sigma);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()));
    poses.emplace_back(q, Eigen::Vector3d(0.1 * i, 0.02 * i, 0.0));
    s.gt.push_back({static_cast<double>(i), poses.back()});
    s.times[KeyframeId{1, static_cast<uint32_t>(i)}] = i;
  }
  auto edge = [&](int a, int b) {
    PoseGraphEdge e;
    e.from = {1, static_cast<uint32_t>(a)};
    e.to = {1, static_cast<uint32_t>(b)};
    const Rigid3d rel = poses[a].Inverse() * poses[b];
    const Eigen::Vector3d w(noise(rng), noise(rng), noise(rng));
    // error = measured^-1 * true = Exp(w)
    const Eigen::Quaterniond measured =
        rel.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized())).conjugate();
    e.from_from_to = Sim3d(measured, rel.translation, 1.0);
    e.information = Matrix7d::Identity() * 1e4;
    e.information.block<3, 3>(3, 3) = Eigen::Matrix3d::Identity() / (claimed_sigma * claimed_sigma);
    s.graph.edges.push_back(e);
  };
  for (int i = 0; i + 1 < n; ++i) {
    edge(i, i + 1);
    if (i >= 5 && i % 3 == 0) edge(i, i - 5);
  }
  return s;
}

TEST(EdgeConsistency, RightInformationGivesChiSquareWithThreeDegrees) {
  const Scene s = MakeScene(400, 0.001, 0.001, 7);
  auto errors = EdgeRotationErrors(s.graph, s.times, s.gt, 0.01);
  ASSERT_TRUE(errors.ok()) << errors.message();
  const EdgeKindConsistency odo = Summarise(*errors, EdgeKind::kOdometry);
  const EdgeKindConsistency other = Summarise(*errors, EdgeKind::kOther);
  EXPECT_EQ(odo.edges, 399);
  EXPECT_EQ(other.edges, 131);  // i = 6, 9, ..., 396
  // Mean of 399 chi-square(3) draws: 3 +- 0.12 (one standard deviation); median 2.37.
  EXPECT_NEAR(odo.mean_nees, 3.0, 0.4);
  EXPECT_NEAR(odo.median_nees, 2.37, 0.4);
  EXPECT_NEAR(other.mean_nees, 3.0, 0.7);
  EXPECT_NEAR(odo.mean_sigma_deg, 0.001 * 180.0 / M_PI, 1e-9);
  // Mean angle of a 3-D Gaussian error: sigma * sqrt(8 / pi).
  EXPECT_NEAR(odo.mean_error_deg, 0.001 * std::sqrt(8.0 / M_PI) * 180.0 / M_PI, 0.01);
}

TEST(EdgeConsistency, OverConfidentInformationShowsAsLargeNees) {
  // Claimed sigma a third of the real one: NEES nine times larger.
  const Scene s = MakeScene(400, 0.003, 0.001, 8);
  auto errors = EdgeRotationErrors(s.graph, s.times, s.gt, 0.01);
  ASSERT_TRUE(errors.ok()) << errors.message();
  EXPECT_NEAR(Summarise(*errors, EdgeKind::kOdometry).mean_nees, 27.0, 3.5);
}

TEST(EdgeConsistency, SecondEdgeBetweenNeighboursIsNotOdometryAndEdgesWithoutTruthAreLeftOut) {
  Scene s = MakeScene(10, 0.001, 0.001, 9);
  const size_t before = s.graph.edges.size();
  s.graph.edges.push_back(s.graph.edges[0]);  // a constraint between keyframes 0 and 1
  PoseGraphEdge far = s.graph.edges[0];
  far.to = {1, 99};  // no timestamp
  s.graph.edges.push_back(far);
  auto errors = EdgeRotationErrors(s.graph, s.times, s.gt, 0.01);
  ASSERT_TRUE(errors.ok()) << errors.message();
  ASSERT_EQ(errors->size(), before + 1);
  EXPECT_EQ(errors->back().kind, EdgeKind::kOther);
  EXPECT_EQ(errors->back().from.local, 0u);
  EXPECT_EQ(errors->front().kind, EdgeKind::kOdometry);

  // Ground truth that does not cover the keyframes' times: nothing to score.
  Trajectory late = s.gt;
  for (StampedPose& p : late) p.timestamp_s += 100.0;
  EXPECT_FALSE(EdgeRotationErrors(s.graph, s.times, late, 0.01).ok());
}

}  // namespace
}  // namespace dslam::common
