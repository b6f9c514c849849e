// Small pose-graph scenes for the merge and optimisation tests: a node's map of six
// keyframes along a curve, related to the world by a Sim(3), with its odometry edges.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "common/map/map_types.h"

namespace dslam::testing {

// An edge measured as `from_from_to`, information 100 on every axis.
inline common::PoseGraphEdge Edge(common::KeyframeId from, common::KeyframeId to,
                                  const common::Sim3d& from_from_to) {
  common::PoseGraphEdge e;
  e.from = from;
  e.to = to;
  e.from_from_to = from_from_to;
  e.information = common::Matrix7d::Identity() * 100;
  return e;
}

// A pose on the curve y = 0.1 x^2, turned by `yaw` about z.
inline common::Sim3d CurvePose(double x, double yaw) {
  return common::Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(x, 0.1 * x * x, 0.0), 1.0);
}

// Node `node`'s map: six keyframes from x0 along the curve, exact odometry edges;
// world_from_map relates it to the world.
struct NodeMap {
  uint32_t node;
  common::Sim3d world_from_map;
  std::vector<common::Sim3d> world_from_kf;
  common::PoseGraph graph;
  std::vector<common::Keyframe> keyframes;

  NodeMap(uint32_t n, common::Sim3d wfm, double x0) : node(n), world_from_map(wfm) {
    graph.node = n;
    for (uint32_t i = 0; i < 6; ++i) {
      world_from_kf.push_back(CurvePose(x0 + 0.2 * i, 0.05 * i));
      const common::Sim3d map_from_kf = world_from_map.Inverse() * world_from_kf.back();
      graph.vertices.push_back({{n, i}, map_from_kf});
      common::Keyframe kf;
      kf.id = {n, i};
      kf.timestamp_s = 100.0 * n + i;
      kf.map_from_kf = map_from_kf;
      keyframes.push_back(kf);
      if (i > 0)
        graph.edges.push_back(Edge({n, i - 1}, {n, i}, graph.vertices[i - 1].map_from_kf.Inverse() * map_from_kf));
    }
  }
  const common::Sim3d& map_from_kf(uint32_t i) const { return graph.vertices[i].map_from_kf; }
};

// Two maps of one place: `peer`'s map relates to `own`'s by the truth own_map_from_peer_map.
// The merge command a correct but imprecise merge would give: its transform 3 deg and 5 cm
// off the truth, three exact correspondences (own keyframes 3-5 with peer keyframes 0-2).
inline common::MergeCommand InexactMerge(const NodeMap& own, const NodeMap& peer) {
  const common::Sim3d truth = own.world_from_map.Inverse() * peer.world_from_map;
  common::MergeCommand cmd;
  cmd.peer_node = peer.node;
  cmd.own_map_from_peer_map =
      common::Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * M_PI / 180, Eigen::Vector3d::UnitY())),
                    Eigen::Vector3d(0.05, 0, 0), 1.0) *
      truth;
  for (uint32_t i = 0; i < 3; ++i) {
    common::KeyframeCorrespondence c;
    c.own = {own.node, i + 3};
    c.peer = {peer.node, i};
    c.own_from_peer = own.map_from_kf(i + 3).Inverse() * truth * peer.map_from_kf(i);
    c.inliers = 80;
    cmd.correspondences.push_back(c);
  }
  return cmd;
}

// The whole map as the peer sends it after a merge.
inline common::MapTransfer Transfer(const NodeMap& map) {
  common::MapTransfer transfer;
  transfer.node = map.node;
  transfer.keyframes = map.keyframes;
  transfer.pose_graph = map.graph;
  return transfer;
}

}  // namespace dslam::testing
