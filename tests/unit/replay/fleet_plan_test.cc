// dslam-replay's plan and its transform accounting (tools/replay): what an agent sends is
// the recorded map moved by its start transform, consistently for poses, depth, features
// and pose-graph edges; merges are scored back through the applied transforms.
#include "replay/fleet_plan.h"

#include <gtest/gtest.h>

#include "replay/fleet_score.h"

namespace dslam::tools {
namespace {

common::Sim3d Pose(double angle, double x, double s = 1.0) {
  return common::Sim3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d(0.3, 1, 0.2).normalized())),
      Eigen::Vector3d(x, 0.1 * x, 0.5), s);
}

// A stream of `n` keyframes along a line, posed in its place's world (recorded map = world).
RecordedStream Stream(uint32_t node, const std::string& place, int n) {
  RecordedStream s;
  s.node = node;
  s.place = place;
  for (int i = 0; i < n; ++i) {
    auto kf = std::make_shared<common::Keyframe>();
    kf->id = {node, static_cast<uint32_t>(i)};
    kf->timestamp_s = 1000 + i;
    kf->map_from_kf = Pose(0.05 * i, 0.1 * i);
    kf->inv_depth = cv::Mat(4, 4, CV_32FC1, cv::Scalar(2.0f));
    kf->variance = cv::Mat(4, 4, CV_32FC1, cv::Scalar(0.01f));
    common::Feature f;
    f.point_in_kf = Eigen::Vector3f(0.1f, -0.2f, 0.5f);
    kf->features.push_back(f);
    s.poses[kf->id] = kf->map_from_kf;
    s.truth.push_back({kf->timestamp_s, kf->map_from_kf.ToRigid()});
    if (i > 0)
      s.edges.push_back(
          {{node, static_cast<uint32_t>(i - 1)},
           kf->id,
           s.poses[{node, static_cast<uint32_t>(i - 1)}].Inverse() * kf->map_from_kf});
    s.keyframes.push_back(kf);
  }
  return s;
}

TEST(FleetPlan, AssignsStreamsRoundRobinWithSpreadStartsAndSeededTransforms) {
  const std::vector<RecordedStream> streams = {Stream(1, "p", 12), Stream(2, "q", 12)};
  FleetPlanOptions o;
  o.agents = 6;
  auto plan = PlanFleet(o, streams);
  ASSERT_TRUE(plan.ok()) << plan.message();
  ASSERT_EQ(plan->size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ((*plan)[i].node, 101u + i);
    EXPECT_EQ((*plan)[i].stream, i % 2);
    EXPECT_EQ((*plan)[i].keyframes, 12u);
  }
  // Three copies of each stream start a third of it apart.
  EXPECT_EQ((*plan)[0].start, 0u);
  EXPECT_EQ((*plan)[2].start, 4u);
  EXPECT_EQ((*plan)[4].start, 8u);
  EXPECT_EQ(AgentKeyframe((*plan)[4], streams, 5)->id.local, 1u);  // wrapped around
  // Every agent has a start transform of its own; the same seed gives the same ones.
  EXPECT_GT(
      ((*plan)[0].map_from_recorded.translation - (*plan)[1].map_from_recorded.translation).norm(),
      1e-3);
  auto again = PlanFleet(o, streams);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)[3].map_from_recorded.translation, (*plan)[3].map_from_recorded.translation);
  o.agents = 0;
  EXPECT_FALSE(PlanFleet(o, streams).ok());
}

TEST(FleetPlan, ReplayedKeyframeIsTheRecordedOneMovedByTheStartTransform) {
  const RecordedStream stream = Stream(1, "p", 3);
  AgentPlan agent;
  agent.node = 7;
  agent.keyframes = 3;
  agent.map_from_recorded = Pose(1.1, 2.0, 1.7);
  const common::Keyframe& recorded = *stream.keyframes[2];
  const common::Keyframe kf = ReplayedKeyframe(recorded, recorded.map_from_kf, agent, 2);
  EXPECT_EQ(kf.id.node, 7u);
  EXPECT_EQ(kf.id.local, 2u);
  // A feature's point lands where the start transform puts the recorded one.
  const Eigen::Vector3d recorded_in_map =
      recorded.map_from_kf * recorded.features[0].point_in_kf.cast<double>();
  const Eigen::Vector3d replayed_in_map =
      kf.map_from_kf * kf.features[0].point_in_kf.cast<double>();
  EXPECT_LT((replayed_in_map - agent.map_from_recorded * recorded_in_map).norm(), 1e-5);
  // Depth is in the new map's units; the keyframe pose keeps the recorded keyframe scale.
  EXPECT_NEAR(kf.inv_depth.at<float>(1, 1) * 1.7, 2.0, 1e-5);
  EXPECT_NEAR(kf.variance.at<float>(1, 1) * 1.7 * 1.7, 0.01, 1e-6);
  EXPECT_NEAR(kf.map_from_kf.scale, recorded.map_from_kf.scale, 1e-9);
  // Pose-graph edges still agree with the replayed vertices.
  const common::PoseGraph graph = ReplayedPoseGraph(agent, {stream}, 3, 1);
  ASSERT_EQ(graph.vertices.size(), 3u);
  ASSERT_EQ(graph.edges.size(), 2u);
  const common::Sim3d predicted =
      graph.vertices[0].map_from_kf.Inverse() * graph.vertices[1].map_from_kf;
  EXPECT_LT((predicted.translation - graph.edges[0].from_from_to.translation).norm(), 1e-6);
  EXPECT_EQ(graph.edges[0].from.node, 7u);
}

MergeEvent Merge(uint32_t a, uint32_t b, const common::Sim3d& a_from_b) {
  MergeEvent e;
  e.node_a = a;
  e.node_b = b;
  e.map_a_from_map_b = a_from_b;
  e.timestamps_a = {1001, 1002};
  e.timestamps_b = {1003};
  return e;
}

TEST(FleetScore, RightMergesUndoTheAppliedTransformsWrongOnesAreCounted) {
  const std::vector<RecordedStream> streams = {Stream(1, "p", 10), Stream(2, "q", 10)};
  FleetPlanOptions o;
  o.agents = 4;  // 101, 103 replay stream 1 (place p); 102, 104 stream 2 (place q)
  auto plan = PlanFleet(o, streams);
  ASSERT_TRUE(plan.ok());
  const auto& A = *plan;
  // The true map_101_from_map_103: both recorded maps are the same world.
  const common::Sim3d truth = A[0].map_from_recorded * A[2].map_from_recorded.Inverse();
  auto right = ScoreFleet(streams, A, {Merge(101, 103, truth)});
  ASSERT_TRUE(right.ok()) << right.message();
  EXPECT_EQ(right->expected_pairs, 2);  // 101-103 and 102-104
  EXPECT_EQ(right->merged_pairs, 1);
  EXPECT_EQ(right->wrong_merges, 0);
  ASSERT_EQ(right->merges.size(), 1u);
  EXPECT_LT(right->merges[0].rotation_deg, 1e-3);
  EXPECT_LT(right->merges[0].translation_m, 1e-6);

  // 10 degrees off about the world's z axis (in the replayed map of 101): wrong.
  const common::Sim3d turn(Eigen::Quaterniond(Eigen::AngleAxisd(0.1745, Eigen::Vector3d::UnitZ())),
                           Eigen::Vector3d::Zero(), 1.0);
  const common::Sim3d off = A[0].map_from_recorded * turn * A[2].map_from_recorded.Inverse();
  auto wrong = ScoreFleet(streams, A, {Merge(101, 103, off), Merge(101, 102, truth)});
  ASSERT_TRUE(wrong.ok());
  EXPECT_EQ(wrong->wrong_merges, 2);  // off by 10 deg; and two places share nothing
  EXPECT_EQ(wrong->merged_pairs, 0);
  EXPECT_NEAR(wrong->merges[0].rotation_deg, 10.0, 0.1);
  EXPECT_TRUE(wrong->merges[0].wrong);
  EXPECT_FALSE(wrong->merges[1].same_place);
}

TEST(FleetScore, PairsJoinThroughOtherAgents) {
  const std::vector<RecordedStream> streams = {Stream(1, "p", 10)};
  FleetPlanOptions o;
  o.agents = 3;
  auto plan = PlanFleet(o, streams);
  ASSERT_TRUE(plan.ok());
  const auto& A = *plan;
  const auto t = [&](int i, int j) {
    return A[i].map_from_recorded * A[j].map_from_recorded.Inverse();
  };
  auto score = ScoreFleet(streams, A, {Merge(101, 102, t(0, 1)), Merge(103, 102, t(2, 1))});
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->expected_pairs, 3);
  EXPECT_EQ(score->merged_pairs, 3);  // 101-103 through 102
  EXPECT_EQ(score->wrong_merges, 0);
}

}  // namespace
}  // namespace dslam::tools
