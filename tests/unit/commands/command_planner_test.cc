#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "mnode/commands/command_planner.h"
#include "support/output_files.h"

namespace dslam::mnode {
namespace {

using common::KeyframeId;
using common::Sim3d;

DetectedOverlap Overlap(KeyframeId q, KeyframeId m, int matches, double offset = 0.1) {
  DetectedOverlap o;
  o.query = q;
  o.match = m;
  o.matches = matches;
  o.inliers = matches / 2;
  o.query_from_match = Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(offset, 0, 0), 1.0);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d p(0.1 * i, 0.05 * (i % 3), 1.0 + 0.1 * (i % 4));
    o.points_in_match.push_back(p);
    o.points_in_query.push_back(o.query_from_match * p);
  }
  return o;
}

std::optional<Sim3d> Identity(KeyframeId) { return Sim3d(); }

using dslam::testing::CountLines;

TEST(CommandPlanner, LoopClosureSentOncePerPair) {
  CommandPlanner planner({120}, nullptr);
  auto first = planner.OnOverlaps({Overlap({1, 40}, {1, 2}, 30)}, Identity);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].to_node, 1u);
  const auto& lc = std::get<common::LoopClosureCommand>(first[0].command);
  EXPECT_EQ(lc.a, (KeyframeId{1, 40}));
  EXPECT_EQ(lc.b, (KeyframeId{1, 2}));
  EXPECT_TRUE(planner.OnOverlaps({Overlap({1, 2}, {1, 40}, 30)}, Identity).empty());
  EXPECT_EQ(planner.loops_issued(), 1);
}

// Sub-maps: an overlap between two maps of one node is a loop closure for that node (which
// joins them with it); a sub-map's overlaps with another node wait until the node's pose
// graph shows the join, and then count for the node's first map.
TEST(CommandPlanner, SubMapsJoinByLoopClosureAndMergeOnlyAfterTheJoin) {
  const uint32_t sub = common::SubmapId(1, 1);
  CommandPlanner planner({50}, nullptr);
  planner.SetNodeAddress(1, "10.0.0.1:7001");
  planner.SetNodeAddress(2, "10.0.0.2:7002");
  planner.OnKeyframe({sub, 0});
  EXPECT_FALSE(planner.VertexOf(sub).has_value());
  EXPECT_EQ(planner.VertexOf(1), 1u);

  auto lc = planner.OnOverlaps({Overlap({sub, 4}, {1, 7}, 30)}, Identity);
  ASSERT_EQ(lc.size(), 1u);
  EXPECT_EQ(lc[0].to_node, 1u);  // the owner, not the sub-map's id
  EXPECT_EQ(std::get<common::LoopClosureCommand>(lc[0].command).a, (KeyframeId{sub, 4}));

  // Not joined yet: overlaps of the sub-map with node 2 build no fusion-graph weight.
  EXPECT_TRUE(planner.OnOverlaps({Overlap({2, 5}, {sub, 6}, 60)}, Identity).empty());
  EXPECT_EQ(planner.graph().Weight(1, 2), 0);
  EXPECT_EQ(planner.graph().Weight(2, sub), 0);

  // Node 1's pose graph now links the two maps: the sub-map's overlaps count for node 1.
  common::PoseGraph g;
  g.node = 1;
  common::PoseGraphEdge e;
  e.from = {sub, 4};
  e.to = {1, 7};
  g.edges.push_back(e);
  planner.OnPoseGraph(g);
  EXPECT_EQ(planner.VertexOf(sub), 1u);
  auto cmds = planner.OnOverlaps({Overlap({2, 6}, {sub, 7}, 60)}, Identity);
  ASSERT_EQ(cmds.size(), 2u);
  const auto& to1 = std::get<common::MergeCommand>(cmds[0].command);
  EXPECT_EQ(cmds[0].to_node, 1u);
  EXPECT_EQ(to1.peer_node, 2u);
  ASSERT_EQ(to1.correspondences.size(), 1u);
  EXPECT_EQ(to1.correspondences[0].own, (KeyframeId{sub, 7}));  // true keyframe ids
}

TEST(CommandPlanner, MergeOrdersBothNodesOnceWithInverseTransforms) {
  const std::string path = (std::filesystem::temp_directory_path() / "dslam_planner_events.jsonl").string();
  std::filesystem::remove(path);
  EventLog log;
  ASSERT_TRUE(log.Open(path).ok());
  CommandPlanner planner({50}, &log);
  planner.SetNodeAddress(1, "10.0.0.1:7001");
  planner.SetNodeAddress(2, "10.0.0.2:7002");
  planner.SetNodeSize(1, 30);
  planner.SetNodeSize(2, 10);
  // The decision is recorded, both commands at once, before its event is written.
  std::vector<std::pair<OutgoingCommand, OutgoingCommand>> recorded;
  int merge_events_when_recorded = -1;
  planner.SetMergeRecorder([&](const OutgoingCommand& a, const OutgoingCommand& b) {
    recorded.emplace_back(a, b);
    merge_events_when_recorded = CountLines(path, "\"merge\"");
    return common::Status::Ok();
  });
  EXPECT_TRUE(planner.OnOverlaps({Overlap({2, 5}, {1, 3}, 40)}, Identity).empty());
  EXPECT_TRUE(recorded.empty());
  auto cmds = planner.OnOverlaps({Overlap({2, 6}, {1, 4}, 40)}, Identity);
  ASSERT_EQ(cmds.size(), 2u);
  ASSERT_EQ(recorded.size(), 1u);
  EXPECT_EQ(merge_events_when_recorded, 0);
  EXPECT_EQ(recorded[0].first.to_node, 1u);
  EXPECT_EQ(recorded[0].second.to_node, 2u);
  EXPECT_EQ(std::get<common::MergeCommand>(recorded[0].second.command).peer_node, 1u);
  const auto& to1 = std::get<common::MergeCommand>(cmds[0].command);
  const auto& to2 = std::get<common::MergeCommand>(cmds[1].command);
  EXPECT_EQ(cmds[0].to_node, 1u);
  EXPECT_EQ(to1.peer_node, 2u);
  EXPECT_EQ(to1.peer_address, "10.0.0.2:7002");
  EXPECT_EQ(to2.peer_address, "10.0.0.1:7001");
  EXPECT_FALSE(to1.send_map);  // node 1 is heavier: it receives
  EXPECT_TRUE(to2.send_map);
  EXPECT_TRUE((to1.own_map_from_peer_map * to2.own_map_from_peer_map)
                  .ToMatrix()
                  .isApprox(Eigen::Matrix4d::Identity(), 1e-9));
  ASSERT_EQ(to1.correspondences.size(), 2u);
  EXPECT_EQ(to1.correspondences[0].own.node, 1u);
  EXPECT_EQ(to2.correspondences[0].own.node, 2u);
  // The same pair is never ordered to merge again; a later verified pair between the
  // merged maps goes to both nodes, each with its own keyframe first, once (after the two
  // pairs of the decision, sent again with the maps' first refit).
  auto later = planner.OnOverlaps({Overlap({2, 7}, {1, 5}, 400)}, Identity);
  ASSERT_EQ(later.size(), 6u);
  EXPECT_EQ(later[4].to_node, 2u);
  EXPECT_EQ(later[5].to_node, 1u);
  const auto& at2 = std::get<common::LoopClosureCommand>(later[4].command);
  const auto& at1 = std::get<common::LoopClosureCommand>(later[5].command);
  EXPECT_EQ(at2.a, (KeyframeId{2, 7}));
  EXPECT_EQ(at1.a, (KeyframeId{1, 5}));
  EXPECT_TRUE((at1.a_from_b * at2.a_from_b).ToMatrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
  EXPECT_TRUE(planner.OnOverlaps({Overlap({1, 5}, {2, 7}, 400)}, Identity).empty());
  // Nor with a node's first keyframes (their depth is biased; FusionGraphOptions).
  EXPECT_TRUE(planner.OnOverlaps({Overlap({2, 1}, {1, 6}, 400)}, Identity).empty());
  EXPECT_EQ(planner.merges_issued(), 1);
  EXPECT_EQ(planner.inter_map_issued(), 1);
  EXPECT_EQ(planner.loops_issued(), 0);
  EXPECT_EQ(CountLines(path, "\"merge\""), 1);
  EXPECT_EQ(recorded.size(), 1u);  // loop closures across the merged maps are not merges
  EXPECT_EQ(CountLines(path, "inter_map_edge"), 1);
  EXPECT_EQ(CountLines(path, "refit_moved_deg"), 1);  // how far the merge moved since
  EXPECT_EQ(CountLines(path, "\"overlap\""), 5);
}

// Later pairs that disagree with the merge move the mnode's refit of the maps' transform;
// every pair sent before, the decision's included, then goes to the nodes again with the new
// transform, so that their joined graphs do not average the old fit with the new one.
TEST(CommandPlanner, ARefitSendsEveryEarlierPairAgainWithTheNewTransform) {
  CommandPlanner planner({50}, nullptr);
  planner.SetNodeAddress(1, "10.0.0.1:7001");
  planner.SetNodeAddress(2, "10.0.0.2:7002");
  EXPECT_TRUE(planner.OnOverlaps({Overlap({2, 5}, {1, 3}, 40)}, Identity).empty());
  ASSERT_EQ(planner.OnOverlaps({Overlap({2, 6}, {1, 4}, 40)}, Identity).size(), 2u);  // the merge
  // Later pairs put node 2's map 0.2 from node 1's (the decision: 0.1). The first is fitted
  // at once with the decision's pairs; the next three reuse that fit.
  ASSERT_EQ(planner.OnOverlaps({Overlap({2, 7}, {1, 5}, 400, 0.2)}, Identity).size(), 2u + 4u);
  for (uint32_t i = 0; i < 3; ++i)
    ASSERT_EQ(planner.OnOverlaps({Overlap({2, 8 + i}, {1, 6 + i}, 400, 0.2)}, Identity).size(), 2u);
  // The seventh pair refits: 50 of the 70 pooled points say 0.2.
  const auto refit = planner.OnOverlaps({Overlap({2, 11}, {1, 9}, 400, 0.2)}, Identity);
  ASSERT_EQ(refit.size(), 2u * 7u);
  const std::optional<Sim3d> map_1_from_map_2 = planner.graph().MapTransform(1, 2, Identity);
  ASSERT_TRUE(map_1_from_map_2.has_value());
  EXPECT_LT(map_1_from_map_2->translation.x(), -0.14);  // moved from the decision's -0.1
  std::set<std::pair<KeyframeId, KeyframeId>> at_node1;
  for (const OutgoingCommand& c : refit) {
    const auto& lc = std::get<common::LoopClosureCommand>(c.command);
    EXPECT_EQ(common::MapOwner(lc.a.node), c.to_node);
    if (c.to_node != 1) continue;
    at_node1.insert({lc.a, lc.b});
    // Identity keyframe poses: every pair's edge is the refitted map_1_from_map_2.
    EXPECT_TRUE(lc.a_from_b.ToMatrix().isApprox(map_1_from_map_2->ToMatrix(), 1e-9))
        << lc.a.ToString() << " - " << lc.b.ToString();
  }
  EXPECT_EQ(at_node1.size(), 7u);
  EXPECT_TRUE(at_node1.count({KeyframeId{1, 3}, KeyframeId{2, 5}}));  // the decision's pairs
  EXPECT_TRUE(at_node1.count({KeyframeId{1, 4}, KeyframeId{2, 6}}));
  EXPECT_EQ(planner.inter_map_issued(), 5);  // new pairs, not the pairs sent again
}

// An mnode restarted from its state dir (mnode/state/) learns on where it stopped: the
// overlaps found before the restart are back in the fusion graph and the pairs sent before
// it are known, so the refit that a later pair triggers pools the earlier overlaps and sends
// every earlier pair again, exactly as the mnode would have without the restart.
TEST(CommandPlanner, ARestartedPlannerRefitsAndResendsLikeOneThatKeptRunning) {
  struct Persisted {  // what the state dir keeps
    std::vector<DetectedOverlap> overlaps;
    std::vector<std::pair<uint32_t, common::MergeCommand>> merges;
    std::vector<common::LoopClosureCommand> loops;
  } persisted;
  CommandPlanner running({50}, nullptr);
  running.SetNodeAddress(1, "10.0.0.1:7001");
  running.SetNodeAddress(2, "10.0.0.2:7002");
  auto feed = [&](const DetectedOverlap& o) {
    persisted.overlaps.push_back(o);
    for (const OutgoingCommand& c : running.OnOverlaps({o}, Identity)) {
      if (const auto* lc = std::get_if<common::LoopClosureCommand>(&c.command))
        persisted.loops.push_back(*lc);
      else
        persisted.merges.emplace_back(c.to_node, std::get<common::MergeCommand>(c.command));
    }
  };
  feed(Overlap({2, 5}, {1, 3}, 40));
  feed(Overlap({2, 6}, {1, 4}, 40));  // the merge
  for (uint32_t i = 0; i < 4; ++i) feed(Overlap({2, 7 + i}, {1, 5 + i}, 400, 0.2));
  ASSERT_EQ(persisted.merges.size(), 2u);

  CommandPlanner restarted({50}, nullptr);
  restarted.SetNodeAddress(1, "10.0.0.1:7001");
  restarted.SetNodeAddress(2, "10.0.0.2:7002");
  for (const DetectedOverlap& o : persisted.overlaps) restarted.RestoreOverlap(o);
  restarted.RestoreMerged(1, 2);
  for (const auto& [to, command] : persisted.merges) restarted.RestoreIssuedMerge(to, command);
  for (const common::LoopClosureCommand& c : persisted.loops) restarted.RestoreLoop(c.a, c.b, c.inliers);

  // The seventh pair refits (50 of the 70 pooled points say 0.2) and sends all seven again.
  const DetectedOverlap seventh = Overlap({2, 11}, {1, 9}, 400, 0.2);
  const auto expected = running.OnOverlaps({seventh}, Identity);
  const auto after_restart = restarted.OnOverlaps({seventh}, Identity);
  ASSERT_EQ(expected.size(), 2u * 7u);
  ASSERT_EQ(after_restart.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    const auto& want = std::get<common::LoopClosureCommand>(expected[i].command);
    const auto& got = std::get<common::LoopClosureCommand>(after_restart[i].command);
    EXPECT_EQ(after_restart[i].to_node, expected[i].to_node);
    EXPECT_EQ(got.a, want.a);
    EXPECT_EQ(got.b, want.b);
    EXPECT_EQ(got.inliers, want.inliers);
    EXPECT_TRUE(got.a_from_b.ToMatrix().isApprox(want.a_from_b.ToMatrix(), 1e-9))
        << got.a.ToString() << " - " << got.b.ToString();
  }
  // Nothing decided before the restart is decided again.
  EXPECT_TRUE(restarted.OnOverlaps({Overlap({2, 7}, {1, 5}, 400, 0.2)}, Identity).empty());
  EXPECT_EQ(restarted.merges_issued(), 0);
}

// A node that connects again gets its merges again (it may be a restarted process that knows
// nothing of them), and a node at a new address has its peers told where it is now.
TEST(CommandPlanner, MergesAreDeliveredAgainWhenANodeConnectsAgain) {
  CommandPlanner planner({50}, nullptr);
  EXPECT_TRUE(planner.SetNodeAddress(1, "10.0.0.1:7001").empty());
  EXPECT_TRUE(planner.SetNodeAddress(2, "10.0.0.2:7002").empty());
  planner.SetNodeSize(1, 30);
  planner.SetNodeSize(2, 10);
  planner.OnOverlaps({Overlap({2, 5}, {1, 3}, 40)}, Identity);
  const auto issued = planner.OnOverlaps({Overlap({2, 6}, {1, 4}, 40)}, Identity);
  ASSERT_EQ(issued.size(), 2u);

  // Node 1 reconnects from the same address: only its own command, unchanged.
  auto again = planner.SetNodeAddress(1, "10.0.0.1:7001");
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].to_node, 1u);
  const auto& to1 = std::get<common::MergeCommand>(again[0].command);
  EXPECT_EQ(to1.peer_node, 2u);
  EXPECT_EQ(to1.peer_address, "10.0.0.2:7002");
  EXPECT_TRUE(to1.own_map_from_peer_map.ToMatrix().isApprox(
      std::get<common::MergeCommand>(issued[0].command).own_map_from_peer_map.ToMatrix(), 1e-12));

  // Node 1 restarted at another port: its command, and node 2's with the new address.
  again = planner.SetNodeAddress(1, "10.0.0.1:7101");
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].to_node + again[1].to_node, 3u);
  for (const auto& c : again) {
    if (c.to_node == 2) {
      EXPECT_EQ(std::get<common::MergeCommand>(c.command).peer_address, "10.0.0.1:7101");
    }
  }
  EXPECT_EQ(planner.merges_issued(), 1);  // delivered again, not decided again

  // After a restart of the mnode: the restored command goes to its node on connect, and the
  // pair is never ordered again.
  CommandPlanner restarted({50}, nullptr);
  restarted.RestoreIssuedMerge(2, std::get<common::MergeCommand>(issued[1].command));
  again = restarted.SetNodeAddress(2, "10.0.0.2:7002");
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].to_node, 2u);
  EXPECT_TRUE(restarted.graph().Joined(1, 2));
  EXPECT_TRUE(restarted.SetNodeAddress(3, "10.0.0.3:7003").empty());
}

}  // namespace
}  // namespace dslam::mnode
