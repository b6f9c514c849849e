// A busy collaboration thread never stalls the network: while the hub is held, a merged peer
// floods it; the event that finds the hub's queue full closes that peer's connection (the
// hub's side closes it, no heartbeat timeout), while another peer on the same listener and
// the mnode link stay up. Released, the hub drains its queue, the flooding peer connects
// again and gets the hub's whole map, as after any reconnection.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "enode/collab/collab_hub.h"
#include "support/plane_keyframe.h"
#include "test_links.h"
#include "test_messages.h"

namespace dslam::enode {
namespace {

using Clock = std::chrono::steady_clock;
using testing::Observed;

size_t Maps(const Observed& seen) { return seen.All<common::MapTransfer>().size(); }

TEST(CollabHubOverflow, AFullQueueClosesOnlyTheFloodingConnection) {
  testing::StandInMnode mnode;

  // The hub under test; its map observer can hold the hub thread.
  std::mutex hold_mutex;
  std::condition_variable hold_cv;
  bool hold = false, held = false;
  CollabHubOptions o;
  o.node_id = 1;
  o.link.mnode = mnode.address();
  o.on_map_update = [&](const MapUpdate&) {
    std::unique_lock<std::mutex> lock(hold_mutex);
    if (!hold) return;
    held = true;
    hold_cv.notify_all();
    hold_cv.wait(lock, [&] { return !hold; });
  };
  CollabHub hub(o, nullptr);
  ASSERT_TRUE(hub.Start().ok());
  const std::string listener = mnode.WaitForListener();
  ASSERT_TRUE(mnode.OrderMerge(1, 2).ok());
  ASSERT_TRUE(mnode.OrderMerge(1, 3).ok());
  Observed two, three;
  auto flooder = testing::ConnectPeer(2, listener, &two);
  auto quiet = testing::ConnectPeer(3, listener, &three);
  // Each connection of a merged peer gets the hub's map: the merges are in place.
  ASSERT_TRUE(two.WaitFor([&] { return Maps(two) >= 1; }));
  ASSERT_TRUE(three.WaitFor([&] { return Maps(three) >= 1; }));

  // Hold the hub thread (in the observer of its next map update).
  {
    std::lock_guard<std::mutex> lock(hold_mutex);
    hold = true;
  }
  hub.OnOwnKeyframe(std::make_shared<const common::Keyframe>(
      dslam::testing::PlaneKeyframe({1, 0}, common::Sim3d(), 1.0, /*with_image=*/true)));
  {
    std::unique_lock<std::mutex> lock(hold_mutex);
    ASSERT_TRUE(
        hold_cv.wait_until(lock, Clock::now() + std::chrono::seconds(30), [&] { return held; }));
  }
  // More events than the hub's queue holds (4096).
  for (int i = 0; i < 5000; ++i) {
    common::VirtualObject object = common::testing::MakeTestObject(2);
    object.id = (uint64_t{2} << 32) | static_cast<uint64_t>(i);
    ASSERT_TRUE(flooder->Send(object, common::Priority::kControl).ok());
  }
  ASSERT_TRUE(two.WaitFor([&] { return two.disconnected.has_value(); }))
      << "the flooding peer's connection was never closed";
  EXPECT_EQ(two.disconnected->find("timeout"), std::string::npos)
      << "the hub's io thread stalled (the peer timed out): " << *two.disconnected;
  EXPECT_TRUE(quiet->connected()) << "another peer's connection was affected";
  EXPECT_TRUE(mnode.Connected(1));

  // Released: the flooding peer connects again and gets the whole map again.
  {
    std::lock_guard<std::mutex> lock(hold_mutex);
    hold = false;
  }
  hold_cv.notify_all();
  EXPECT_TRUE(two.WaitFor([&] { return two.connected && Maps(two) >= 2; }))
      << "the closed peer did not get the map again after reconnecting";
  EXPECT_TRUE(quiet->connected());
  EXPECT_EQ(three.disconnected, std::nullopt);
  flooder->Stop();
  quiet->Stop();
  hub.Finish();
}

}  // namespace
}  // namespace dslam::enode
