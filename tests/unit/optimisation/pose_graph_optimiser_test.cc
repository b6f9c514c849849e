#include "enode/optimisation/pose_graph_optimiser.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/geometry/umeyama.h"
#include "enode/optimisation/sim3_residual.h"

namespace dslam::enode {
namespace {

using common::KeyframeId;
using common::Matrix7d;
using common::PoseGraph;
using common::PoseGraphEdge;
using common::PoseGraphVertex;
using common::Sim3d;
using common::Vector7d;

// Ground truth: `n` keyframes on a circle of radius 2 m, camera looking at the centre.
std::vector<Sim3d> CircleTrajectory(int n) {
  std::vector<Sim3d> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    const Eigen::Quaterniond r(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()));
    poses.emplace_back(r, Eigen::Vector3d(2.0 * std::sin(a), 0.1 * std::sin(3 * a), 2.0 * std::cos(a)), 1.0);
  }
  return poses;
}

// Odometry edges i -> i+1 from the truth, each corrupted by `bias` (a constant drift), the
// vertices chained from the drifted odometry, and one exact loop edge last -> first.
PoseGraph DriftedLoop(const std::vector<Sim3d>& truth, const Sim3d& bias, double loop_weight,
                      double odometry_weight = 1.0) {
  PoseGraph g;
  const int n = static_cast<int>(truth.size());
  Sim3d pose = truth[0];
  for (int i = 0; i < n; ++i) {
    g.vertices.push_back({KeyframeId{1, static_cast<uint32_t>(i)}, pose});
    if (i + 1 < n) {
      const Sim3d measured = truth[i].Inverse() * truth[i + 1] * bias;
      g.edges.push_back({KeyframeId{1, static_cast<uint32_t>(i)},
                         KeyframeId{1, static_cast<uint32_t>(i + 1)}, measured,
                         odometry_weight * Matrix7d::Identity()});
      pose = pose * measured;
    }
  }
  g.edges.push_back({KeyframeId{1, static_cast<uint32_t>(n - 1)}, KeyframeId{1, 0},
                     truth[n - 1].Inverse() * truth[0], loop_weight * Matrix7d::Identity()});
  return g;
}

// RMS position error after the best Sim(3) alignment to the truth.
double AlignedAte(const std::vector<PoseGraphVertex>& v, const std::vector<Sim3d>& truth) {
  std::vector<Eigen::Vector3d> est, gt;
  for (size_t i = 0; i < v.size(); ++i) {
    est.push_back(v[i].map_from_kf.translation);
    gt.push_back(truth[i].translation);
  }
  const Sim3d gt_from_est = *common::AlignUmeyama(est, gt, true);
  double sum = 0.0;
  for (size_t i = 0; i < est.size(); ++i) sum += (gt_from_est * est[i] - gt[i]).squaredNorm();
  return std::sqrt(sum / est.size());
}

TEST(PoseGraphOptimiser, ClosesDriftedLoop) {
  const std::vector<Sim3d> truth = CircleTrajectory(40);
  const Sim3d bias(Eigen::Quaterniond(Eigen::AngleAxisd(0.015, Eigen::Vector3d(0.3, 1, 0.2).normalized())),
                   Eigen::Vector3d(0.015, -0.005, 0.01), 1.0);
  const PoseGraph g = DriftedLoop(truth, bias, 100.0);
  const double ate_before = AlignedAte(g.vertices, truth);
  PoseGraphOptimiserOptions options;
  options.loss = PoseGraphOptimiserOptions::Loss::kNone;
  const auto r = OptimisePoseGraph(g, options);
  ASSERT_TRUE(r.ok()) << r.message();
  const double ate_after = AlignedAte(r->vertices, truth);
  RecordProperty("ate_before_m", std::to_string(ate_before));
  RecordProperty("ate_after_m", std::to_string(ate_after));
  EXPECT_GT(ate_before, 0.2);
  EXPECT_LT(ate_after, 0.1 * ate_before);
  EXPECT_LT(ate_after, 0.03);
  EXPECT_LT(r->summary.final_cost, 0.01 * r->summary.initial_cost);
  EXPECT_GT(r->summary.iterations, 1);
  EXPECT_EQ(r->summary.edges_used, 40);
  EXPECT_EQ(r->summary.fixed_vertices, 1);
  // The first vertex is the gauge.
  EXPECT_LT((r->vertices[0].map_from_kf.translation - g.vertices[0].map_from_kf.translation).norm(), 1e-12);
}

TEST(PoseGraphOptimiser, Sim3LoopEdgeCorrectsScaleDrift) {
  const std::vector<Sim3d> truth = CircleTrajectory(40);
  const Sim3d bias(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 1.02);  // 2% per edge
  const PoseGraph g = DriftedLoop(truth, bias, 100.0);
  const auto r = OptimisePoseGraph(g, PoseGraphOptimiserOptions{});
  ASSERT_TRUE(r.ok()) << r.message();
  const double ate_before = AlignedAte(g.vertices, truth);
  const double ate_after = AlignedAte(r->vertices, truth);
  RecordProperty("ate_before_m", std::to_string(ate_before));
  RecordProperty("ate_after_m", std::to_string(ate_after));
  EXPECT_GT(ate_before, 0.3);
  EXPECT_LT(ate_after, 0.1 * ate_before);
  // The keyframe scales come back to a common value (truth: all 1, first fixed at 1).
  const double last_scale_before = g.vertices.back().map_from_kf.scale;
  EXPECT_GT(last_scale_before, 1.9);  // 1.02^39
  double worst = 0.0;
  for (const PoseGraphVertex& v : r->vertices) worst = std::max(worst, std::abs(std::log(v.map_from_kf.scale)));
  EXPECT_LT(worst, 0.5 * std::log(last_scale_before));
}

TEST(PoseGraphOptimiser, GivenFixedVertexStaysFixed) {
  const std::vector<Sim3d> truth = CircleTrajectory(20);
  const Sim3d bias(Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d(0.02, 0, 0), 1.01);
  const PoseGraph g = DriftedLoop(truth, bias, 50.0);
  PoseGraphOptimiserOptions options;
  options.fixed = {KeyframeId{1, 7}};
  const auto r = OptimisePoseGraph(g, options);
  ASSERT_TRUE(r.ok()) << r.message();
  const Sim3d& before = g.vertices[7].map_from_kf;
  const Sim3d& after = r->vertices[7].map_from_kf;
  EXPECT_LT((after.translation - before.translation).norm(), 1e-12);
  EXPECT_LT(common::RotationAngle(after.rotation * before.rotation.conjugate()), 1e-12);
  EXPECT_NEAR(after.scale, before.scale, 1e-12);
  // Others moved (vertex 0 is not the gauge any more).
  EXPECT_GT((r->vertices[0].map_from_kf.translation - g.vertices[0].map_from_kf.translation).norm(), 1e-3);
  EXPECT_LT(r->summary.final_cost, 0.05 * r->summary.initial_cost);
}

TEST(PoseGraphOptimiser, ConsistentGraphIsUnchanged) {
  const std::vector<Sim3d> truth = CircleTrajectory(10);
  const PoseGraph g = DriftedLoop(truth, Sim3d(), 1.0);
  const auto r = OptimisePoseGraph(g, {});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->summary.initial_cost, 1e-20);
  for (size_t i = 0; i < g.vertices.size(); ++i)
    EXPECT_LT((r->vertices[i].map_from_kf.translation - truth[i].translation).norm(), 1e-9);
}

TEST(PoseGraphOptimiser, RobustLossResistsWrongLoopEdge) {
  const std::vector<Sim3d> truth = CircleTrajectory(30);
  PoseGraph g = DriftedLoop(truth, Sim3d(), 1.0, 100.0);  // consistent, confident odometry
  // A wrong "loop closure" between 0 and 15: 3 m off.
  g.edges.push_back({KeyframeId{1, 0}, KeyframeId{1, 15},
                     truth[0].Inverse() * truth[15] * Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(3, 0, 0), 1.0),
                     Matrix7d::Identity()});
  PoseGraphOptimiserOptions robust;
  robust.loss = PoseGraphOptimiserOptions::Loss::kCauchy;
  robust.loss_scale = 0.3;
  PoseGraphOptimiserOptions plain;
  plain.loss = PoseGraphOptimiserOptions::Loss::kNone;
  const auto r_robust = OptimisePoseGraph(g, robust);
  const auto r_plain = OptimisePoseGraph(g, plain);
  ASSERT_TRUE(r_robust.ok() && r_plain.ok());
  const double ate_robust = AlignedAte(r_robust->vertices, truth);
  const double ate_plain = AlignedAte(r_plain->vertices, truth);
  EXPECT_GT(ate_plain, 0.02);
  EXPECT_LT(ate_robust, 0.5 * ate_plain);
}

TEST(PoseGraphOptimiser, RejectsBadGraphs) {
  const std::vector<Sim3d> truth = CircleTrajectory(5);
  PoseGraph g = DriftedLoop(truth, Sim3d(), 1.0);
  PoseGraph bad_info = g;
  bad_info.edges[0].information(3, 3) = -1.0;
  EXPECT_FALSE(OptimisePoseGraph(bad_info, {}).ok());
  PoseGraph dup = g;
  dup.vertices.push_back(dup.vertices[0]);
  EXPECT_FALSE(OptimisePoseGraph(dup, {}).ok());
  PoseGraphOptimiserOptions missing_fixed;
  missing_fixed.fixed = {KeyframeId{9, 9}};
  EXPECT_FALSE(OptimisePoseGraph(g, missing_fixed).ok());
  PoseGraph dangling = g;
  dangling.edges.push_back({KeyframeId{1, 0}, KeyframeId{7, 7}, Sim3d(), Matrix7d::Identity()});
  const auto skipped = OptimisePoseGraph(dangling, {});
  ASSERT_TRUE(skipped.ok());
  EXPECT_EQ(skipped->summary.edges_skipped, 1);
  PoseGraphOptimiserOptions strict;
  strict.skip_dangling_edges = false;
  EXPECT_FALSE(OptimisePoseGraph(dangling, strict).ok());
  PoseGraphOptimiserOptions bad_options;
  bad_options.max_iterations = 0;
  EXPECT_FALSE(OptimisePoseGraph(g, bad_options).ok());
}

// The templated log used inside the cost equals common::Sim3d::Log.
TEST(Sim3Residual, TemplatedLogMatchesSim3Log) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  for (double magnitude : {0.0, 1e-9, 1e-5, 0.1, 1.0, 2.5}) {
    for (int k = 0; k < 5; ++k) {
      Vector7d xi;
      for (int j = 0; j < 7; ++j) xi(j) = magnitude * g(rng);
      const Sim3d s = Sim3d::Exp(xi);
      const Vector7d expected = s.Log();
      const Vector7d got = internal::LogSim3<double>(s.rotation, s.translation, std::log(s.scale));
      EXPECT_LT((got - expected).norm(), 1e-9 * (1.0 + expected.norm())) << magnitude;
    }
  }
}

}  // namespace
}  // namespace dslam::enode
