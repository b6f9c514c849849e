// CollabLink's byte statistics are the net layer's own count of what it queued: a message is
// encoded once (by common::Client / common::Server), a keyframe the mnode link drops and a
// message to a peer that is not connected cost nothing, and a message to a peer costs
// exactly its envelope as the link encoded it.
#include "enode/collab/collab_link.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <numeric>

#include "common/net/server.h"
#include "common/wire/codec.h"
#include "test_messages.h"

namespace dslam::enode {
namespace {

using Clock = std::chrono::steady_clock;

CollabLinkOptions Options(const std::string& mnode) {
  CollabLinkOptions o;
  o.node_id = 3;
  o.mnode = mnode;
  o.wire_depth_confidence_t = 0;  // the keyframe leaves as it is
  return o;
}

// An mnode address where nobody listens: the link queues until its bound, then drops.
std::string UnreachableMnode() {
  common::Server probe;
  common::ServerOptions o;
  CHECK(probe.Start(o, {}).ok());
  const std::string address = "127.0.0.1:" + std::to_string(probe.port());
  probe.Stop();
  return address;
}

TEST(CollabLinkStats, CountsOnlyTheKeyframesTheMnodeLinkQueued) {
  CollabLink link;
  const auto take_all = [](const CollabEvent&) { return true; };
  ASSERT_TRUE(link.Start(Options(UnreachableMnode()), take_all).ok());
  constexpr int kSent = 80;  // more than the link's bound of queued keyframes (64)
  for (int i = 0; i < kSent; ++i)
    link.SendKeyframe(common::testing::MakeTestKeyframe(3, i, 160, 120, 20));
  const CollabStats stats = link.stats();
  link.Stop();
  EXPECT_GT(stats.keyframes_dropped, 0u);
  EXPECT_EQ(stats.keyframe_bytes.size() + stats.keyframes_dropped, static_cast<size_t>(kSent))
      << "a dropped keyframe was counted as sent";
  const double sum = std::accumulate(stats.keyframe_bytes.begin(), stats.keyframe_bytes.end(), 0.0);
  EXPECT_EQ(static_cast<double>(stats.bytes_to_mnode), sum);
  for (double b : stats.keyframe_bytes) EXPECT_GT(b, 1000.0);
}

TEST(CollabLinkStats, PeerBytesAreTheQueuedEnvelope) {
  // A peer's merge listener that records who connected.
  common::Server peer;
  std::mutex mutex;
  std::condition_variable cv;
  bool connected = false;
  common::ServerOptions so;
  so.node_id = 9;
  so.role = common::NodeRole::kEnode;
  common::ServerCallbacks callbacks;
  callbacks.on_connected = [&](const common::PeerInfo&) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      connected = true;
    }
    cv.notify_all();
  };
  callbacks.on_message = [](const common::PeerInfo&, common::Envelope) {};
  ASSERT_TRUE(peer.Start(so, std::move(callbacks)).ok());

  CollabLink link;
  ASSERT_TRUE(link.Start(Options(""), [](const CollabEvent&) { return true; }).ok());
  const common::PoseGraph graph = common::testing::MakeTestPoseGraph(3, 5);
  EXPECT_FALSE(link.SendToPeer(9, graph, common::Priority::kBulk).ok());
  EXPECT_EQ(link.stats().bytes_to_peers, 0u) << "a message to no connection was counted";

  ASSERT_TRUE(link.ConnectPeer(9, "127.0.0.1:" + std::to_string(peer.port())).ok());
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(
        cv.wait_until(lock, Clock::now() + std::chrono::seconds(20), [&] { return connected; }));
  }
  ASSERT_TRUE(link.SendToPeer(9, graph, common::Priority::kBulk).ok());
  // The link's envelope: this protocol version, our node, a small sequence number (one
  // varint byte, like any sequence below 128).
  auto expected = common::Encode(common::Envelope{common::kProtocolVersion, 5, 3, graph});
  ASSERT_TRUE(expected.ok());
  EXPECT_EQ(link.stats().bytes_to_peers, expected->size());
  link.Stop();
  peer.Stop();
}

}  // namespace
}  // namespace dslam::enode
