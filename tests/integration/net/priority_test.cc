// Commands overtake bulk data: queued bulk messages, and the parts of a bulk message that
// is already being written. The receiver is a raw peer that does not read until everything
// is queued, so the socket buffers fill and the order is decided by the sender's queue.
#include <gtest/gtest.h>

#include "common/net/server.h"
#include "net_test_util.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

using testing::Inbox;
using testing::RawPeer;

// A pose graph of about `mb` MiB (cheap to encode, unlike a PNG).
PoseGraph BigPoseGraph(uint32_t node, int mb) {
  PoseGraph g;
  g.node = node;
  const int vertices = mb * (1 << 20) / 90;
  g.vertices.resize(vertices);
  for (int i = 0; i < vertices; ++i) g.vertices[i].id = {node, static_cast<uint32_t>(i)};
  return g;
}

class PriorityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ServerOptions options;
    options.node_id = 100;
    options.connection.timeout = std::chrono::seconds(30);
    ServerCallbacks callbacks;
    callbacks.on_connected = [this](const PeerInfo& p) { connected_.Add(p.node_id); };
    ASSERT_TRUE(server_.Start(options, callbacks).ok());
  }
  Inbox<uint32_t> connected_;
  Server server_;  // after the inbox it writes to
};

// Reads until the command arrives; returns how many bulk messages came before it.
int BulkBeforeCommand(RawPeer* raw, int* bulk_total, int expected_bulk) {
  int before = -1, bulk = 0;
  while (bulk < expected_bulk || before < 0) {
    auto e = raw->ReadEnvelope();
    if (!e.ok()) {
      ADD_FAILURE() << e.message();
      return -1;
    }
    if (std::holds_alternative<PoseGraph>(e->payload)) ++bulk;
    if (std::holds_alternative<LoopClosureCommand>(e->payload)) before = bulk;
  }
  *bulk_total = bulk;
  return before;
}

TEST_F(PriorityTest, CommandOvertakesQueuedBulkMessages) {
  RawPeer raw(server_.port(), std::chrono::seconds(30));
  ASSERT_TRUE(raw.Handshake(2));
  ASSERT_TRUE(connected_.WaitForCount(1));
  constexpr int kBulk = 12;
  const PoseGraph big = BigPoseGraph(2, 4);  // ~4 MiB each, 48 MiB in total
  for (int i = 0; i < kBulk; ++i) ASSERT_TRUE(server_.Send(2, big, Priority::kBulk).ok());
  ASSERT_TRUE(server_.Send(2, testing::MakeTestLoopClosure(2), Priority::kControl).ok());
  int total = 0;
  const int before = BulkBeforeCommand(&raw, &total, kBulk);
  EXPECT_EQ(total, kBulk);
  std::printf("bulk messages delivered before the command: %d of %d\n", before, total);
  // At most what fits in the kernel's socket buffers (a few MiB) left before the command.
  EXPECT_GE(before, 0);
  EXPECT_LT(before, kBulk / 2) << "the command waited behind queued keyframes";
}

TEST_F(PriorityTest, CommandDoesNotWaitForALargeMessageInFlight) {
  RawPeer raw(server_.port(), std::chrono::seconds(30));
  ASSERT_TRUE(raw.Handshake(2));
  ASSERT_TRUE(connected_.WaitForCount(1));
  // One 40 MiB message: sent as 256 KiB fragments, the command goes between two of them.
  ASSERT_TRUE(server_.Send(2, BigPoseGraph(2, 40), Priority::kBulk).ok());
  ASSERT_TRUE(server_.Send(2, testing::MakeTestLoopClosure(2), Priority::kControl).ok());
  int total = 0;
  EXPECT_EQ(BulkBeforeCommand(&raw, &total, 1), 0);
  EXPECT_EQ(total, 1);
}

}  // namespace
}  // namespace dslam::common
