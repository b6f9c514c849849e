// Cubes placed in the AR window reach merged peers like scripted ones: two enodes'
// collaboration threads (CollabHub) on 127.0.0.1, a stand-in mnode that orders the merge,
// and window edits (CollabHub::OnArEdit) before and after it. The peer ends up with every
// cube, its anchor keyframe placed in the peer's frame, and follows resizes and removals.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <future>
#include <map>
#include <mutex>

#include "common/net/server.h"
#include "enode/collab/collab_hub.h"
#include "support/plane_keyframe.h"

namespace dslam::enode {
namespace {

using common::Sim3d;
using Clock = std::chrono::steady_clock;

// A keyframe looking at the plane z = 2 (depth at every 2nd pixel), at `map_from_kf`.
common::Keyframe PlaneKeyframe(common::KeyframeId id, const Sim3d& map_from_kf) {
  return testing::PlaneKeyframe(id, map_from_kf, 1.0, true);
}

ArSurface Surface(const common::Keyframe& kf) {
  auto points = std::make_shared<std::vector<Eigen::Vector3d>>();
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2)
      points->push_back(kf.camera.Unproject(Eigen::Vector2d(x, y)) / kf.inv_depth.at<float>(y, x));
  ArSurface s;
  s.keyframe = kf.id;
  s.points_in_kf = points;
  s.camera = kf.camera;
  return s;
}

// One enode's collaboration thread and what it tells its map observers.
class Node {
 public:
  Node(uint32_t id, const std::string& mnode) {
    CollabHubOptions o;
    o.node_id = id;
    o.link.mnode = mnode;
    o.on_map_update = [this](const MapUpdate& u) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        last_ = u;
      }
      cv_.notify_all();
    };
    hub_ = std::make_unique<CollabHub>(o, nullptr);
  }
  CollabHub& hub() { return *hub_; }

  ArEditResult Edit(ArEdit edit) {
    std::promise<ArEditResult> done;
    hub_->OnArEdit(std::move(edit), [&done](const ArEditResult& r) { done.set_value(r); });
    return done.get_future().get();
  }
  // Waits up to 20 s for a map update that satisfies `ok`.
  template <typename Ok>
  bool WaitFor(Ok ok) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_until(lock, Clock::now() + std::chrono::seconds(20),
                          [&] { return last_ && ok(*last_); });
  }
  static std::optional<common::VirtualObject> Find(const MapUpdate& u, uint64_t id) {
    for (const auto& o : u.objects)
      if (o.id == id) return o;
    return std::nullopt;
  }
  static bool HasKeyframe(const MapUpdate& u, common::KeyframeId id) {
    for (const auto& k : u.keyframes)
      if (k.keyframe->id == id) return true;
    return false;
  }

 private:
  std::unique_ptr<CollabHub> hub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<MapUpdate> last_;  // guarded by mutex_
};

// Accepts the enodes and tells the test where their merge listeners are.
class StandInMnode {
 public:
  common::Status Start() {
    common::ServerCallbacks callbacks;
    callbacks.on_connected = [this](const common::PeerInfo& peer) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        listeners_[peer.node_id] = peer.listen_address;
      }
      cv_.notify_all();
    };
    callbacks.on_message = [](const common::PeerInfo&, common::Envelope) {};
    common::ServerOptions options;
    options.node_id = 1000;  // the mnode's id; any valid one
    return server_.Start(options, std::move(callbacks));
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(server_.port()); }
  bool WaitConnected(uint32_t a, uint32_t b) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_until(lock, Clock::now() + std::chrono::seconds(20),
                          [&] { return listeners_.count(a) && listeners_.count(b); });
  }
  // Both maps share one frame here: the merge transform is the identity.
  common::Status OrderMerge(uint32_t receiver, uint32_t sender) {
    common::MergeCommand to_receiver, to_sender;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      to_receiver.peer_node = sender;
      to_receiver.peer_address = listeners_[sender];
      to_sender.peer_node = receiver;
      to_sender.peer_address = listeners_[receiver];
    }
    to_sender.send_map = true;
    DSLAM_RETURN_IF_ERROR(server_.Send(receiver, to_receiver, common::Priority::kControl));
    return server_.Send(sender, to_sender, common::Priority::kControl);
  }
  void Stop() { server_.Stop(); }

 private:
  common::Server server_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<uint32_t, std::string> listeners_;  // guarded by mutex_
};

TEST(CollabArPeers, WindowCubesReachTheMergedPeer) {
  StandInMnode mnode;
  ASSERT_TRUE(mnode.Start().ok());
  Node one(1, mnode.address()), two(2, mnode.address());
  ASSERT_TRUE(one.hub().Start().ok());
  ASSERT_TRUE(two.hub().Start().ok());
  const common::Keyframe kf1 = PlaneKeyframe({1, 0}, Sim3d());
  const common::Keyframe kf2 =
      PlaneKeyframe({2, 0}, Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0, 0), 1.0));
  one.hub().OnOwnKeyframe(std::make_shared<const common::Keyframe>(kf1));
  two.hub().OnOwnKeyframe(std::make_shared<const common::Keyframe>(kf2));
  ASSERT_TRUE(mnode.WaitConnected(1, 2));

  // Node 2's user clicks before the merge: the cube travels with node 2's map.
  ArEdit place;
  place.surface = Surface(kf2);
  place.surface.cam_from_kf = Sim3d();
  place.pixel = Eigen::Vector2d(160, 120);
  const ArEditResult before = two.Edit(place);
  ASSERT_TRUE(before.status.ok()) << before.status.message();
  const uint64_t a = before.object->id;
  EXPECT_EQ(a, uint64_t{2} << 32);

  ASSERT_TRUE(mnode.OrderMerge(1, 2).ok());
  ASSERT_TRUE(one.WaitFor([&](const MapUpdate& u) {
    return Node::Find(u, a) && Node::HasKeyframe(u, kf2.id);
  })) << "node 2's cube (or its anchor keyframe) never reached node 1";

  // After the merge: a new cube, a resize and a removal reach the peer one by one.
  place.pixel = Eigen::Vector2d(60, 200);
  const ArEditResult after = two.Edit(place);
  ASSERT_TRUE(after.status.ok());
  const uint64_t b = after.object->id;
  ASSERT_TRUE(one.WaitFor([&](const MapUpdate& u) { return Node::Find(u, b).has_value(); }));
  ArEdit resize;
  resize.kind = ArEdit::Kind::kResize;
  resize.object = a;
  resize.factor = 1.25;
  ASSERT_TRUE(two.Edit(resize).status.ok());
  ArEdit remove;
  remove.kind = ArEdit::Kind::kRemove;
  remove.object = b;
  ASSERT_TRUE(two.Edit(remove).status.ok());
  ASSERT_TRUE(one.WaitFor([&](const MapUpdate& u) {
    const auto oa = Node::Find(u, a), ob = Node::Find(u, b);
    return oa && ob && ob->removed && std::abs(oa->size - 1.25 * before.object->size) < 1e-9;
  })) << "node 1 did not follow the resize and the removal";
  // Node 1 cannot edit node 2's cube.
  remove.object = a;
  EXPECT_FALSE(one.Edit(remove).status.ok());

  // And the other way: node 1's cube reaches node 2, owner and anchor kept.
  ArEdit place1;
  place1.surface = Surface(kf1);
  place1.pixel = Eigen::Vector2d(100, 100);
  const ArEditResult mine = one.Edit(place1);
  ASSERT_TRUE(mine.status.ok());
  ASSERT_TRUE(two.WaitFor([&](const MapUpdate& u) {
    const auto o = Node::Find(u, mine.object->id);
    return o && o->owner == 1 && o->anchor == kf1.id;
  }));

  one.hub().Finish();
  two.hub().Finish();
  mnode.Stop();
  std::vector<uint64_t> ids;
  for (const auto& o : one.hub().Objects()) ids.push_back(o.id);
  EXPECT_EQ(ids.size(), 3u);
}

}  // namespace
}  // namespace dslam::enode
