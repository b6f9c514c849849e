// PoseGraphParts: a sub-map's keyframes form a part with its own frame; an edge to the
// first part moves the sub-map into that frame (exactly, for an exact edge), later sub-map
// keyframes take the same correction, and the gauge has one anchor per part.
#include <gtest/gtest.h>

#include "enode/optimisation/pose_graph_parts.h"

namespace dslam::enode {
namespace {

using common::KeyframeId;
using common::PoseGraph;
using common::PoseGraphEdge;
using common::Sim3d;

Sim3d Pose(double x, double y, double yaw, double scale = 1.0) {
  return Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
               Eigen::Vector3d(x, y, 0.1 * x), scale);
}

PoseGraphEdge Edge(KeyframeId from, const Sim3d& from_pose, KeyframeId to, const Sim3d& to_pose) {
  PoseGraphEdge e;
  e.from = from;
  e.to = to;
  e.from_from_to = from_pose.Inverse() * to_pose;
  return e;
}

void ExpectNear(const Sim3d& a, const Sim3d& b) {
  EXPECT_LT((a.translation - b.translation).norm(), 1e-9);
  EXPECT_LT(a.rotation.angularDistance(b.rotation), 1e-9);
  EXPECT_NEAR(a.scale, b.scale, 1e-9);
}

TEST(PoseGraphParts, AnEdgeMovesTheSubMapIntoTheFirstMapsFrame) {
  // Truth: five keyframes on a path. The node's map holds 1:0..1:2 in the true frame; the
  // sub-map 1.1 holds the next two in a frame of its own (rotated, shifted, scaled).
  const std::vector<Sim3d> truth = {Pose(0, 0, 0), Pose(1, 0, 0.1), Pose(2, 0.5, 0.2), Pose(3, 1, 0.3),
                                    Pose(4, 1.2, 0.4)};
  const Sim3d sub_from_world = Pose(-5, 2, 1.2, 0.4);
  const uint32_t sub = common::SubmapId(1, 1);
  const std::vector<KeyframeId> ids = {{1, 0}, {1, 1}, {1, 2}, {sub, 0}, {sub, 1}};
  PoseGraphParts parts;
  PoseGraph graph;
  for (int i = 0; i < 5; ++i) {
    const Sim3d raw = i < 3 ? truth[i] : sub_from_world * truth[i];
    std::optional<KeyframeId> pred;
    if (i != 0 && i != 3) pred = ids[i - 1];
    graph.vertices.push_back({ids[i], parts.AddVertex(ids[i], raw, pred)});
    ExpectNear(graph.vertices.back().map_from_kf, raw);  // nothing joined yet
  }
  EXPECT_EQ(parts.NumParts(), 2);
  EXPECT_EQ(parts.Anchors(), (std::vector<KeyframeId>{ids[0], ids[3]}));
  EXPECT_EQ(parts.Detached().size(), 2u);
  EXPECT_EQ(parts.Detached().at(ids[4]), sub);

  // An exact loop closure between 1.1:1 and 1:2 joins them.
  const std::optional<uint32_t> moved = parts.Join(Edge(ids[4], truth[4], ids[2], truth[2]), &graph);
  ASSERT_TRUE(moved.has_value());
  EXPECT_EQ(*moved, sub);
  EXPECT_EQ(parts.NumParts(), 1);
  EXPECT_TRUE(parts.Detached().empty());
  EXPECT_EQ(parts.Anchors(), (std::vector<KeyframeId>{ids[0]}));
  for (int i = 0; i < 5; ++i) ExpectNear(graph.vertices[i].map_from_kf, truth[i]);
  // A second edge between the same parts changes nothing.
  EXPECT_FALSE(parts.Join(Edge(ids[3], truth[3], ids[1], truth[1]), &graph).has_value());

  // Mapping keeps chaining the sub-map in its old frame; the next keyframe is corrected.
  const KeyframeId next{sub, 2};
  const Sim3d next_truth = Pose(5, 1.3, 0.5);
  ExpectNear(parts.AddVertex(next, sub_from_world * next_truth, ids[4]), next_truth);
  EXPECT_EQ(parts.PartMap(next), 1u);
}

TEST(PoseGraphParts, TheOlderPartStaysPutWhicheverEndTheEdgeNames) {
  PoseGraphParts parts;
  PoseGraph graph;
  const KeyframeId a{1, 0}, b{common::SubmapId(1, 1), 0};
  const Sim3d ta = Pose(1, 2, 0.3), tb = Pose(2, 2, 0.5);
  graph.vertices.push_back({a, parts.AddVertex(a, ta, std::nullopt)});
  graph.vertices.push_back({b, parts.AddVertex(b, Pose(9, 9, 2.0, 3.0), std::nullopt)});
  // The edge runs from the first map's keyframe to the sub-map's.
  ASSERT_TRUE(parts.Join(Edge(a, ta, b, tb), &graph).has_value());
  ExpectNear(graph.vertices[0].map_from_kf, ta);
  ExpectNear(graph.vertices[1].map_from_kf, tb);
}

TEST(PoseGraphParts, SeedFindsTheConnectedPartsOfALoadedGraph) {
  PoseGraph graph;
  const uint32_t sub = common::SubmapId(3, 2);
  for (uint32_t i = 0; i < 3; ++i) graph.vertices.push_back({{3, i}, Pose(i, 0, 0)});
  for (uint32_t i = 0; i < 2; ++i) graph.vertices.push_back({{sub, i}, Pose(i, 5, 0)});
  graph.edges.push_back(Edge({3, 0}, Pose(0, 0, 0), {3, 1}, Pose(1, 0, 0)));
  graph.edges.push_back(Edge({3, 1}, Pose(1, 0, 0), {3, 2}, Pose(2, 0, 0)));
  graph.edges.push_back(Edge({sub, 0}, Pose(0, 5, 0), {sub, 1}, Pose(1, 5, 0)));
  PoseGraphParts parts;
  parts.Seed(graph);
  EXPECT_EQ(parts.NumParts(), 2);
  EXPECT_EQ(parts.Anchors(), (std::vector<KeyframeId>{{3, 0}, {sub, 0}}));
  EXPECT_EQ(parts.Detached().size(), 2u);
  // A keyframe continuing the loaded sub-map joins its part.
  parts.AddVertex({sub, 2}, Pose(2, 5, 0), KeyframeId{sub, 1});
  EXPECT_EQ(parts.PartMap({sub, 2}), sub);
}

TEST(PoseGraphParts, MapIdsNameTheOwnerAndTheSubMap) {
  const uint32_t m = common::SubmapId(65535, 7);
  EXPECT_EQ(common::MapOwner(m), 65535u);
  EXPECT_EQ(common::SubmapIndex(m), 7u);
  EXPECT_EQ(common::MapName(m), "65535.7");
  EXPECT_EQ(common::MapName(12), "12");
  EXPECT_EQ((KeyframeId{m, 4}.ToString()), "65535.7:4");
}

}  // namespace
}  // namespace dslam::enode
