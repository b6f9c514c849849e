// Experiment III's scoring (tools/experiment/real_score.h) and input handling
// (real_run.h) against hand-computed paths and transforms.
#include <cmath>

#include <gtest/gtest.h>

#include "experiment/real_run.h"
#include "experiment/real_score.h"
#include "support/test_data.h"

namespace dslam::tools {
namespace {

using common::Rigid3d;
using common::Sim3d;
using common::StampedPose;
using common::Trajectory;

// Ground truth at t = 0.1 k s, along a curve that is not a line (Umeyama needs that).
Trajectory Curve(int first, int last) {
  Trajectory t;
  for (int k = first; k <= last; ++k) {
    const double x = k;
    t.push_back({0.1 * k, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0.05 * x * x, 0.3 * std::sin(x)))});
  }
  return t;
}

// The estimate a node with map_from_world = `s` would write for ground truth `gt`.
Trajectory InMap(const Trajectory& gt, const Sim3d& map_from_world) {
  Trajectory out;
  for (const auto& p : gt)
    out.push_back({p.timestamp_s, Rigid3d(map_from_world.rotation * p.world_from_cam.rotation,
                                          map_from_world * p.world_from_cam.translation)});
  return out;
}

Trajectory Line(int first, int last) {  // unit steps along x
  Trajectory t;
  for (int k = first; k <= last; ++k)
    t.push_back({0.1 * k, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k, 0, 0))});
  return t;
}

TEST(RealScore, JointPathCountsSharedFramesOnce) {
  std::vector<AgentTrajectories> agents(2);
  agents[0].gt = Line(0, 6);
  agents[1].gt = Line(4, 9);
  agents[0].source = agents[1].source = "seq";
  EXPECT_NEAR(JointPathLength(agents), 9.0, 1e-12);  // frames 0..9 once
  agents[1].source = "other";                         // two sequences: 6 m + 5 m
  EXPECT_NEAR(JointPathLength(agents), 11.0, 1e-12);
}

TEST(RealScore, PeerKeyframesAreWhatOwnDoesNotHold) {
  const Trajectory own = Line(0, 3);
  Trajectory merged = own;
  // A peer keyframe at the same instant as an own one (segments of one sequence), elsewhere.
  merged.push_back({0.1, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(5, 5, 0))});
  merged.push_back({0.7, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(7, 0, 0))});
  const Trajectory peers = PeerKeyframes(merged, own);
  ASSERT_EQ(peers.size(), 2u);
  EXPECT_DOUBLE_EQ(peers[0].world_from_cam.translation.x(), 5.0);
  EXPECT_DOUBLE_EQ(peers[1].timestamp_s, 0.7);
}

TEST(RealScore, MergedAteScoresOwnAndPeerKeyframesAtTheSameInstant) {
  // Two segments of one sequence sharing frames 4..6; node 1 holds its own keyframes and
  // node 2's, all in its map (an exact merge): every keyframe is scored, error zero.
  const Sim3d map_from_world(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())),
                             Eigen::Vector3d(1, 2, 3), 0.5);
  std::vector<AgentTrajectories> agents(2);
  agents[0].gt = Curve(0, 6);
  agents[1].gt = Curve(4, 9);
  agents[0].source = agents[1].source = "seq";
  agents[0].own = InMap(agents[0].gt, map_from_world);
  agents[0].merged = agents[0].own;
  for (const auto& p : InMap(agents[1].gt, map_from_world)) agents[0].merged.push_back(p);
  auto ate = ComputeMergedAte(agents, 0, 0.01);
  ASSERT_TRUE(ate.ok()) << ate.message();
  EXPECT_EQ(ate->own, 7);
  EXPECT_EQ(ate->peers, 6);  // 4..9, including 4..6 at the instants of own keyframes
  EXPECT_LT(ate->ate.stats.rmse, 1e-9);
  EXPECT_NEAR(ate->ate.gt_from_est.scale, 2.0, 1e-9);
}

// Both nodes' maps relative to the world: G_a = world_from_map_a, G_b = world_from_map_b.
struct TwoMaps {
  std::vector<AgentTrajectories> agents{2};
  Sim3d world_from_a, world_from_b;
  TwoMaps() {
    world_from_a = Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                         Eigen::Vector3d(-2, 1, 0.5), 2.0);
    world_from_b = Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(1, 1, 0).normalized())),
                         Eigen::Vector3d(3, 0, -1), 0.25);
    agents[0].gt = Curve(0, 6);
    agents[1].gt = Curve(4, 9);
    agents[0].source = agents[1].source = "seq";
    agents[0].own = InMap(agents[0].gt, world_from_a.Inverse());
    agents[1].own = InMap(agents[1].gt, world_from_b.Inverse());
  }
  // A merge whose error transform (world -> world) is `error`.
  MergeEvent Merge(const Sim3d& error) const {
    MergeEvent e;
    e.node_a = 1;
    e.node_b = 2;
    e.t_s = 12.5;
    e.keyframe_pairs = 3;
    e.inlier_points = 69;
    e.map_a_from_map_b = world_from_a.Inverse() * error * world_from_b;
    e.timestamps_a = {0.2};  // ground truth (2, 0.2, 0.3 sin 2)
    e.timestamps_b = {0.4};  // (4, 0.8, 0.3 sin 4)
    return e;
  }
};

TEST(RealScore, ExactMergeHasNoError) {
  const TwoMaps m;
  auto s = ScoreMergeEvent(m.agents, m.Merge(Sim3d()), 10.0, 0.01);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_LT(s->translation_m, 1e-9);
  EXPECT_LT(s->rotation_deg, 1e-6);
  EXPECT_LT(s->scale_pct, 1e-9);
  EXPECT_EQ(s->keyframe_pairs, 3);
  EXPECT_EQ(s->inlier_points, 69);
  EXPECT_DOUBLE_EQ(s->time_s, 12.5);
}

TEST(RealScore, MergeOffByATranslation) {
  // E shifts the world by (0.3, 0.4, 0): 0.5 m everywhere, 5 % of a 10 m joint path.
  const TwoMaps m;
  auto s = ScoreMergeEvent(m.agents, m.Merge(Sim3d(Eigen::Quaterniond::Identity(), {0.3, 0.4, 0}, 1.0)), 10.0, 0.01);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(s->translation_m, 0.5, 1e-9);
  EXPECT_NEAR(s->translation_pct, 5.0, 1e-7);
  EXPECT_LT(s->rotation_deg, 1e-6);
  EXPECT_LT(s->scale_pct, 1e-9);
}

TEST(RealScore, MergeOffByARotationAndScaleAboutTheOrigin) {
  // E = 1.1 * Rz(90 deg): the centroid of the two keyframes behind the merge,
  // c = (3, 0.5, 0.15 (sin 2 + sin 4)), moves to 1.1 Rz c.
  const TwoMaps m;
  const Eigen::Quaterniond rz(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  auto s = ScoreMergeEvent(m.agents, m.Merge(Sim3d(rz, Eigen::Vector3d::Zero(), 1.1)), 20.0, 0.01);
  ASSERT_TRUE(s.ok()) << s.message();
  const double cz = 0.15 * (std::sin(2.0) + std::sin(4.0));
  const Eigen::Vector3d moved(-1.1 * 0.5, 1.1 * 3, 1.1 * cz);
  const double expected = (moved - Eigen::Vector3d(3, 0.5, cz)).norm();
  EXPECT_NEAR(s->translation_m, expected, 1e-9);
  EXPECT_NEAR(s->translation_pct, 100 * expected / 20.0, 1e-7);
  EXPECT_NEAR(s->rotation_deg, 90.0, 1e-6);
  EXPECT_NEAR(s->scale_pct, 10.0, 1e-7);
}

TEST(RealScore, MergeOfAnUnknownNodeIsAnError) {
  const TwoMaps m;
  MergeEvent e = m.Merge(Sim3d());
  e.node_b = 3;
  EXPECT_FALSE(ScoreMergeEvent(m.agents, e, 10.0, 0.01).ok());
}

TEST(RealScore, SpreadIsMedianAndRange) {
  const Spread s = SpreadOf({3, 1, 10, 2});
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 10);
  EXPECT_EQ(SpreadOf({}).n, 0);
}

TEST(RealRun, ParsesSegmentsAndAgents) {
  auto s = ParseSegments("0-59,40-99");
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(s->size(), 2u);
  EXPECT_EQ((*s)[1].first, 40);
  EXPECT_EQ((*s)[1].second, 99);
  EXPECT_FALSE(ParseSegments("0-59").ok());  // one agent
  EXPECT_FALSE(ParseSegments("0-59,60").ok());
  EXPECT_FALSE(ParseSegments("9-3,4-5").ok());
  EXPECT_FALSE(ParseSegments("0-59,40-99x").ok());
  auto a = ParseAgentSpec("/data/MH_01:euroc:/gt/mh01.csv");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->dataset, "/data/MH_01");
  EXPECT_EQ(a->format, "euroc");
  EXPECT_EQ(a->groundtruth, "/gt/mh01.csv");
  EXPECT_FALSE(ParseAgentSpec("").ok());
}

TEST(RealRun, EurocGroundTruthIsTheCameraNotTheBody) {
  DSLAM_REQUIRE_SHARED_DATA("euroc_v101_micro");
  RealAgent a;
  a.dataset = testing::SharedDataDir() + "/euroc_v101_micro";
  a.first = 10;
  a.last = 40;
  ASSERT_TRUE(ResolveAgent(&a).ok());
  EXPECT_EQ(a.format, "euroc");
  auto cam = LoadAgentGroundTruth(a);
  ASSERT_TRUE(cam.ok()) << cam.message();
  auto body = common::ReadEurocGroundTruth(a.groundtruth);
  ASSERT_TRUE(body.ok());
  auto times = FrameTimes(a);
  ASSERT_TRUE(times.ok());
  // Only the frames 10..40 (20 Hz camera; ground truth at its own rate).
  EXPECT_GE(cam->front().timestamp_s, (*times)[10] - 1e-3);
  EXPECT_LE(cam->back().timestamp_s, (*times)[40] + 1e-3);
  // The camera sits |t_BS| from the body (sensor.yaml's T_BS translation).
  const double t_bs = Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949).norm();
  for (const auto& b : *body) {
    if (std::abs(b.timestamp_s - cam->front().timestamp_s) < 1e-6) {
      EXPECT_NEAR((cam->front().world_from_cam.translation - b.world_from_cam.translation).norm(), t_bs, 1e-6);
    }
  }
}

}  // namespace
}  // namespace dslam::tools
