// The optimisation thread as the one writer of the node's pose graphs: its own keyframes,
// the mnode's loop closures and the merged peers' part of the joined graph all arrive on
// its one queue (OptimisationInput); it solves the joined graph with its own keyframes
// fixed and hands the peers' poses back.
#include <gtest/gtest.h>

#include "enode/merge/joined_map.h"
#include "enode/pipeline/backend_stages.h"
#include "support/node_maps.h"

namespace dslam::enode {
namespace {

using common::Sim3d;
using testing::NodeMap;

// The node's keyframes as constraint search hands them on: each with its odometry edge.
void PushKeyframes(const NodeMap& map, size_t n, common::BoundedQueue<OptimisationInput>* queue) {
  for (uint32_t i = 0; i < n; ++i) {
    FinishedKeyframe fk;
    fk.keyframe = std::make_shared<common::Keyframe>(map.keyframes[i]);
    if (i > 0) fk.edge_from_previous = map.graph.edges[i - 1];
    ASSERT_TRUE(queue->Push(OptimisationInput(std::move(fk))));
  }
}

TEST(OptimisationStage, SolvesTheJoinedGraphWithItsOwnKeyframesFixedAndTakesLoopClosuresOnce) {
  const NodeMap own(1, Sim3d(), 0.0);
  const NodeMap peer(2, Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX())),
                              Eigen::Vector3d(1, 2, 3), 0.4),
                     0.5);

  common::BoundedQueue<OptimisationInput> queue(64);
  RunRecorder recorder;
  std::vector<std::shared_ptr<const common::PoseGraph>> graphs;
  std::vector<std::vector<common::PoseGraphVertex>> peer_solutions;
  OptimisationStage::Sinks sinks;
  sinks.on_optimised = [&](std::shared_ptr<const common::PoseGraph> g) { graphs.push_back(g); };
  sinks.on_peer_poses = [&](std::vector<common::PoseGraphVertex> v) { peer_solutions.push_back(v); };
  OptimisationStage stage(1, PoseGraphOptimiserOptions(), &queue, &recorder, sinks);

  PushKeyframes(own, 6, &queue);

  // The peer's part, as the collaboration thread builds it after an imprecise merge.
  JoinedMap joined(1);
  ASSERT_TRUE(joined.AddLink(testing::InexactMerge(own, peer)).ok());
  ASSERT_TRUE(joined.AddPeerMap(2, testing::Transfer(peer)).ok());
  ASSERT_TRUE(queue.Push(OptimisationInput(PeerGraph{std::make_shared<const common::PoseGraph>(joined.PeerPart())})));

  // A loop closure between two own keyframes, then the same pair again (the mnode repeats).
  common::LoopClosureCommand lc;
  lc.a = {1, 0};
  lc.b = {1, 5};
  lc.a_from_b = own.map_from_kf(0).Inverse() * own.map_from_kf(5);
  lc.inliers = 50;
  ASSERT_TRUE(queue.Push(OptimisationInput(lc)));
  std::swap(lc.a, lc.b);
  lc.a_from_b = lc.a_from_b.Inverse();
  ASSERT_TRUE(queue.Push(OptimisationInput(lc)));
  // Another node's keyframes are not this node's to close.
  common::LoopClosureCommand foreign = lc;
  foreign.b = {2, 1};
  ASSERT_TRUE(queue.Push(OptimisationInput(foreign)));
  queue.Close();
  stage.Run();

  EXPECT_EQ(stage.loop_closures_applied(), 1);
  EXPECT_EQ(stage.graph().edges.size(), 5u + 1u);
  ASSERT_FALSE(graphs.empty());
  EXPECT_EQ(graphs.back()->edges.size(), 6u);
  // Own poses were consistent: fixed in the joined solve, unchanged by their own.
  for (const common::PoseGraphVertex& v : stage.graph().vertices)
    EXPECT_LT((v.map_from_kf.translation - own.map_from_kf(v.id.local).translation).norm(), 1e-6)
        << v.id.ToString();

  // Solved when the peer part arrived and again after each own optimisation.
  ASSERT_GE(peer_solutions.size(), 2u);
  joined.ApplyOptimised(peer_solutions.back());
  ASSERT_EQ(peer_solutions.back().size(), 6u);
  for (uint32_t i = 0; i < 6; ++i) {
    const Sim3d world_est = own.world_from_map * *joined.PeerKeyframePose({2, i});
    EXPECT_LT((world_est.translation - peer.world_from_kf[i].translation).norm(), 1e-4) << i;
  }
}

TEST(OptimisationStage, WithoutAMergeItSolvesNoJoinedGraph) {
  common::BoundedQueue<OptimisationInput> queue(8);
  RunRecorder recorder;
  int peer_solves = 0;
  OptimisationStage::Sinks sinks;
  sinks.on_peer_poses = [&](std::vector<common::PoseGraphVertex>) { ++peer_solves; };
  OptimisationStage stage(1, PoseGraphOptimiserOptions(), &queue, &recorder, sinks);
  const NodeMap own(1, Sim3d(), 0.0);
  PushKeyframes(own, 2, &queue);
  common::LoopClosureCommand lc;
  lc.a = {1, 0};
  lc.b = {1, 1};  // the odometry edge's pair: already in the graph
  lc.a_from_b = own.map_from_kf(0).Inverse() * own.map_from_kf(1);
  ASSERT_TRUE(queue.Push(OptimisationInput(lc)));
  queue.Close();
  stage.Run();
  EXPECT_EQ(stage.loop_closures_applied(), 0);
  EXPECT_EQ(stage.graph().edges.size(), 1u);
  EXPECT_EQ(peer_solves, 0);
}

}  // namespace
}  // namespace dslam::enode
