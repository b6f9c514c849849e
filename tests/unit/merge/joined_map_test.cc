#include <gtest/gtest.h>

#include "enode/merge/joined_map.h"
#include "enode/optimisation/pose_graph_optimiser.h"
#include "support/node_maps.h"

namespace dslam::enode {
namespace {

using common::KeyframeId;
using common::Sim3d;

using testing::CurvePose;
using testing::NodeMap;

TEST(JoinedMap, JointOptimisationCorrectsAnInexactMergeTransform) {
  NodeMap own(1, Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0), 1.0), 0.0);
  NodeMap peer(2, Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX())),
                        Eigen::Vector3d(1, 2, 3), 0.4), 0.5);
  // The merge command's transform is 3 degrees and 5 cm off; correspondences are exact.
  JoinedMap joined(1);
  ASSERT_TRUE(joined.AddLink(testing::InexactMerge(own, peer)).ok());
  ASSERT_TRUE(joined.AddPeerMap(2, testing::Transfer(peer)).ok());
  EXPECT_EQ(joined.NumPeerKeyframes(), 6u);

  const common::PoseGraph g = joined.JoinGraph(own.graph);
  EXPECT_EQ(g.vertices.size(), 12u);
  EXPECT_EQ(g.edges.size(), 5u + 5u + 3u);
  auto initial_error = [&](KeyframeId id) {
    const Sim3d world_est = own.world_from_map * *joined.PeerKeyframePose(id);
    return (world_est.translation - peer.world_from_kf[id.local].translation).norm();
  };
  const double before = initial_error({2, 5});
  EXPECT_GT(before, 0.04);

  PoseGraphOptimiserOptions options;
  options.fixed = {{1, 0}};
  auto result = OptimisePoseGraph(g, options);
  ASSERT_TRUE(result.ok()) << result.message();
  joined.ApplyOptimised(result->vertices);
  for (uint32_t i = 0; i < 6; ++i) EXPECT_LT(initial_error({2, i}), 1e-4) << i;
  // Own poses were already consistent: they stay.
  for (const auto& v : result->vertices) {
    if (v.id.node == 1) {
      EXPECT_LT((v.map_from_kf.translation - own.graph.vertices[v.id.local].map_from_kf.translation).norm(), 1e-4);
    }
  }

  // A later peer keyframe is placed relative to the optimised ones.
  auto late = std::make_shared<common::Keyframe>();
  late->id = {2, 6};
  const Sim3d world_from_late = CurvePose(0.5 + 0.2 * 6, 0.3);
  late->map_from_kf = peer.world_from_map.Inverse() * world_from_late;
  ASSERT_TRUE(joined.AddPeerKeyframe(2, late).ok());
  const Sim3d est = own.world_from_map * *joined.PeerKeyframePose({2, 6});
  EXPECT_LT((est.translation - world_from_late.translation).norm(), 1e-3);
}

// A merge decided on a few pairs whose transform is off (its correspondences agree with it,
// 20 inliers each), the peer's map received and the joined graph solved with our own
// keyframes fixed.
class JoinedMapInexactMerge : public ::testing::Test {
 protected:
  void SetUp() override {
    for (common::KeyframeCorrespondence& c : cmd.correspondences) {  // as wrong as the transform
      c.own_from_peer = own.map_from_kf(c.own.local).Inverse() * cmd.own_map_from_peer_map *
                        peer.map_from_kf(c.peer.local);
      c.inliers = 20;
    }
    ASSERT_TRUE(joined.AddLink(cmd).ok());
    ASSERT_TRUE(joined.AddPeerMap(2, testing::Transfer(peer)).ok());
    Solve();
  }
  void Solve() {
    PoseGraphOptimiserOptions options;
    for (const auto& v : own.graph.vertices) options.fixed.push_back(v.id);
    auto result = OptimisePoseGraph(joined.JoinGraph(own.graph), options);
    ASSERT_TRUE(result.ok()) << result.message();
    joined.ApplyOptimised(result->vertices);
  }
  // Where our joined map puts the peer's keyframe i, against its true place (world units).
  double Error(uint32_t i) const {
    return ((own.world_from_map * *joined.PeerKeyframePose({2, i})).translation - peer.world_from_kf[i].translation).norm();
  }
  // The true relative pose of our keyframe `o` and the peer's `p`.
  Sim3d TrueOwnFromPeer(uint32_t o, uint32_t p) const {
    return own.map_from_kf(o).Inverse() * truth * peer.map_from_kf(p);
  }

  NodeMap own{1, Sim3d(), 0.0};
  NodeMap peer{2,
               Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX())), Eigen::Vector3d(1, 2, 3),
                     0.4),
               0.5};
  const Sim3d truth = own.world_from_map.Inverse() * peer.world_from_map;
  common::MergeCommand cmd = testing::InexactMerge(own, peer);
  JoinedMap joined{1};
};

// Pairs verified later between the maps: the joined graph moves the peer toward where the
// later pairs put it, and MergeMovement says by how much.
TEST_F(JoinedMapInexactMerge, PairsFoundAfterTheMergeCorrectItAndItsMovementIsMeasured) {
  const double before = Error(5);
  EXPECT_GT(before, 0.04);
  EXPECT_LT(joined.MergeMovement(2).rotation_deg, 0.1);

  // Five exact pairs, better supported, verified after the merge; one of them twice.
  for (uint32_t i = 0; i < 5; ++i) {
    common::KeyframeCorrespondence c;
    c.own = {1, i};
    c.peer = {2, 5 - i};
    c.own_from_peer = TrueOwnFromPeer(i, 5 - i);
    c.inliers = 150;
    auto added = joined.AddInterMapEdge(c);
    ASSERT_TRUE(added.ok()) << added.message();
    EXPECT_TRUE(*added);
    if (i == 0) {
      EXPECT_FALSE(*joined.AddInterMapEdge(c));  // deduplicated
    }
  }
  EXPECT_EQ(joined.NumInterMapEdges(), 5u);
  // Peer odometry, the merge's correspondences, the later pairs; 1:4 - 2:1 is both a
  // correspondence of the merge and a later pair: the later edge replaces the merge's.
  EXPECT_EQ(joined.PeerPart().edges.size(), 5u + 3u + 5u - 1u);
  Solve();
  for (uint32_t i = 0; i < 6; ++i) EXPECT_LT(Error(i), 0.25 * before) << i;
  const JoinedMap::Movement moved = joined.MergeMovement(2);
  EXPECT_EQ(moved.keyframes, 6);
  EXPECT_GT(moved.rotation_deg, 2.0);
  EXPECT_LT(moved.rotation_deg, 3.5);

  // Not with a node we have not merged with, nor between two of our own keyframes.
  common::KeyframeCorrespondence stranger;
  stranger.own = {1, 0};
  stranger.peer = {3, 0};
  EXPECT_FALSE(joined.AddInterMapEdge(stranger).ok());
  stranger.peer = {1, 2};
  EXPECT_FALSE(joined.AddInterMapEdge(stranger).ok());
}

// The mnode refits the maps' transform as pairs come and sends every pair again with the
// new fit, the merge's correspondences included: the latest edge of a pair replaces the
// earlier one, so the joined graph follows the new fit instead of averaging it with the old.
TEST_F(JoinedMapInexactMerge, APairSentAgainReplacesItsEarlierEdge) {
  const double before = Error(5);
  EXPECT_GT(before, 0.04);
  const size_t edges = joined.PeerPart().edges.size();

  // The same three pairs again, first with the merge's transform (a first refit that found
  // nothing new), then with the true one (a refit on more pairs), same support.
  for (const bool exact : {false, true}) {
    for (common::KeyframeCorrespondence c : cmd.correspondences) {
      if (exact) c.own_from_peer = TrueOwnFromPeer(c.own.local, c.peer.local);
      auto added = joined.AddInterMapEdge(c);
      ASSERT_TRUE(added.ok()) << added.message();
      EXPECT_TRUE(*added);
      EXPECT_FALSE(*joined.AddInterMapEdge(c));  // nothing new the second time
    }
    EXPECT_EQ(joined.NumInterMapEdges(), 3u);
    EXPECT_EQ(joined.PeerPart().edges.size(), edges);  // replaced, not added
  }
  Solve();
  for (uint32_t i = 0; i < 6; ++i) EXPECT_LT(Error(i), 0.02 * before) << i;
}

TEST(JoinedMap, ChainsAndRefusals) {
  JoinedMap joined(1);
  common::MapTransfer transfer;
  EXPECT_FALSE(joined.AddPeerMap(2, transfer).ok());  // no merge with node 2 yet
  common::MergeCommand cmd;
  cmd.peer_node = 2;
  ASSERT_TRUE(joined.AddLink(cmd).ok());
  // Node 2 forwards what it merged from node 3, and our own keyframe relayed back.
  for (uint32_t n : {2u, 3u, 1u}) {
    common::Keyframe kf;
    kf.id = {n, 0};
    transfer.keyframes.push_back(kf);
  }
  ASSERT_TRUE(joined.AddPeerMap(2, transfer).ok());
  const auto poses = joined.PeerKeyframePoses();
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].id.node, 2u);
  EXPECT_EQ(poses[1].id.node, 3u);
  common::MergeCommand self;
  self.peer_node = 1;
  EXPECT_FALSE(joined.AddLink(self).ok());
  common::VirtualObject bad;
  bad.size = -1;
  EXPECT_FALSE(joined.UpsertObject(bad).ok());
}

}  // namespace
}  // namespace dslam::enode
