// A merged node that starts a sub-map (tracking lost, common::SubmapId) sends that sub-map's
// keyframes to its peers only once a pose graph joins it to the node's first map, at their
// joined poses; until then the peers get neither its keyframes nor its vertices, which are in
// the sub-map's own frame and would be placed wrongly. The mnode gets them at once.
#include <gtest/gtest.h>

#include <algorithm>

#include "enode/collab/collab_hub.h"
#include "support/node_maps.h"
#include "support/plane_keyframe.h"
#include "test_links.h"

namespace dslam::enode {
namespace {

using common::KeyframeId;
using common::Sim3d;
using testing::Observed;

common::Keyframe Keyframe(KeyframeId id, const Sim3d& map_from_kf) {
  return dslam::testing::PlaneKeyframe(id, map_from_kf, 1.0 + id.local, /*with_image=*/true);
}

using dslam::testing::Edge;

bool HasVertex(const common::PoseGraph& g, KeyframeId id) {
  return std::any_of(g.vertices.begin(), g.vertices.end(),
                     [&](const common::PoseGraphVertex& v) { return v.id == id; });
}

// Keyframes `id` the peer received, in order.
std::vector<common::Keyframe> Received(const Observed& seen, KeyframeId id) {
  std::vector<common::Keyframe> out;
  for (const common::Keyframe& kf : seen.All<common::Keyframe>())
    if (kf.id == id) out.push_back(kf);
  return out;
}

// The last pose graph the peer received, if it has revision `revision`.
bool GotGraph(const Observed& seen, uint64_t revision) {
  const auto graphs = seen.All<common::PoseGraph>();
  return !graphs.empty() && graphs.back().revision == revision;
}

TEST(CollabSubmap, PeersGetASubMapsKeyframesOnlyOnceItIsJoined) {
  testing::StandInMnode mnode;
  CollabHubOptions o;
  o.node_id = 1;
  o.link.mnode = mnode.address();
  CollabHub hub(o, nullptr);
  ASSERT_TRUE(hub.Start().ok());
  const std::string listener = mnode.WaitForListener();
  ASSERT_TRUE(mnode.OrderMerge(1, 2).ok());
  Observed peer;
  auto client = testing::ConnectPeer(2, listener, &peer);
  ASSERT_TRUE(peer.WaitFor([&] { return !peer.All<common::MapTransfer>().empty(); }));

  // The first map: keyframes 1:0 and 1:1, joined by odometry.
  const KeyframeId a{1, 0}, b{1, 1};
  const Sim3d pose_b(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.2, 0, 0), 1.0);
  common::PoseGraph graph;
  graph.node = 1;
  graph.revision = 1;
  graph.vertices = {{a, Sim3d()}, {b, pose_b}};
  graph.edges = {Edge(a, b, pose_b)};
  hub.OnOwnKeyframe(std::make_shared<const common::Keyframe>(Keyframe(a, Sim3d())));
  hub.OnOwnKeyframe(std::make_shared<const common::Keyframe>(Keyframe(b, pose_b)));
  hub.OnOwnGraph(graph);
  ASSERT_TRUE(peer.WaitFor([&] { return GotGraph(peer, 1); }));

  // Tracking lost: sub-map 1.1 starts at the origin of a frame of its own.
  const KeyframeId s{common::SubmapId(1, 1), 0};
  hub.OnOwnKeyframe(std::make_shared<const common::Keyframe>(Keyframe(s, Sim3d())));
  graph.revision = 2;
  graph.vertices.push_back({s, Sim3d()});
  hub.OnOwnGraph(graph);
  // Messages to a peer keep their order: by the graph of revision 2, the sub-map's keyframe
  // would have arrived.
  ASSERT_TRUE(peer.WaitFor([&] { return GotGraph(peer, 2); }));
  {
    std::lock_guard<std::mutex> lock(peer.mutex);
    EXPECT_TRUE(Received(peer, s).empty()) << "the sub-map's keyframe went out in its own frame";
    const common::PoseGraph got = peer.All<common::PoseGraph>().back();
    EXPECT_FALSE(HasVertex(got, s)) << "the sub-map's vertex went out in its own frame";
    EXPECT_TRUE(HasVertex(got, b));
  }

  // A loop closure joins the sub-map: its keyframe now sits at `joined` in the first frame.
  const Sim3d joined(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(0.5, 0.1, -0.2), 1.0);
  graph.revision = 3;
  graph.vertices.back().map_from_kf = joined;
  graph.edges.push_back(Edge(b, s, pose_b.Inverse() * joined));
  hub.OnOwnGraph(graph);
  ASSERT_TRUE(peer.WaitFor([&] { return GotGraph(peer, 3); }));
  std::lock_guard<std::mutex> lock(peer.mutex);
  const std::vector<common::Keyframe> got = Received(peer, s);
  ASSERT_EQ(got.size(), 1u) << "the joined sub-map's keyframe did not reach the peer once";
  EXPECT_LT((got[0].map_from_kf.translation - joined.translation).norm(), 1e-9);
  EXPECT_LT(got[0].map_from_kf.rotation.angularDistance(joined.rotation), 1e-9);
  EXPECT_TRUE(HasVertex(peer.All<common::PoseGraph>().back(), s));
  hub.Finish();
}

}  // namespace
}  // namespace dslam::enode
