// Reliable delivery under faults (docs/faults.md): a link cut mid-keyframe, an mnode
// restart with --state-dir. Every keyframe reaches the mnode's store exactly once, in order;
// a merge decided before a restart is never decided again.
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "common/net/mnode_link.h"
#include "fault_proxy.h"
#include "mnode/app.h"
#include "net_test_util.h"
#include "test_messages.h"

namespace dslam::mnode {
namespace {

// Bounded: 20 s.
bool Eventually(const std::function<bool()>& condition) {
  return common::testing::Eventually(condition, std::chrono::seconds(20));
}

std::vector<uint32_t> LocalIds(const KeyframeStore& store, uint32_t node) {
  std::vector<uint32_t> ids;
  for (const auto& kf : store.Keyframes(node)) ids.push_back(kf->id.local);
  return ids;
}

std::vector<uint32_t> Range(uint32_t n) {
  std::vector<uint32_t> v(n);
  for (uint32_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / (name + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  return dir.string();
}

common::MnodeLinkOptions FastLink() {
  common::MnodeLinkOptions options;
  options.initial_backoff = std::chrono::milliseconds(20);
  options.max_backoff = std::chrono::milliseconds(100);
  return options;
}

TEST(FaultDelivery, CutMidKeyframeEveryKeyframeArrivesOnceInOrder) {
  const std::string out = TempDir("fault_cut_");
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = out;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  common::testing::FaultProxy proxy(app.port());
  const size_t kf_bytes =
      common::Encode({common::kProtocolVersion, 1, 1, common::testing::MakeTestKeyframe(1, 0, 320, 240, 20)})
          ->size();
  // Cut the first two connections inside the second and the third keyframe.
  proxy.CutConnectionAfter(kf_bytes + kf_bytes / 2);
  proxy.CutConnectionAfter(kf_bytes / 3);
  common::MnodeLink link;
  ASSERT_TRUE(link.Start("127.0.0.1", proxy.port(), 1, "", {}, FastLink()).ok());
  constexpr uint32_t kCount = 8;
  for (uint32_t i = 0; i < kCount; ++i)
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  ASSERT_TRUE(Eventually([&] { return app.store().KeyframeCount(1) >= kCount; }))
      << app.store().KeyframeCount(1) << " keyframes, " << proxy.cuts() << " cuts";
  EXPECT_TRUE(Eventually([&] { return link.unacked_messages() == 0; }));
  EXPECT_GE(proxy.cuts(), 2);
  EXPECT_GE(proxy.connections(), 3);
  EXPECT_EQ(LocalIds(app.store(), 1), Range(kCount));  // exactly once, in order
  link.Stop();
  app.Stop();
  std::filesystem::remove_all(out);
}

TEST(FaultDelivery, DelayedLinkStillDeliversInOrder) {
  const std::string out = TempDir("fault_delay_");
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = out;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  common::testing::FaultProxy proxy(app.port());
  proxy.SetDelay(std::chrono::milliseconds(3));
  common::MnodeLink link;
  ASSERT_TRUE(link.Start("127.0.0.1", proxy.port(), 4, "", {}, FastLink()).ok());
  for (uint32_t i = 0; i < 5; ++i)
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(4, i, 320, 240, 20)));
  ASSERT_TRUE(link.SendPoseGraph(common::testing::MakeTestPoseGraph(4, 5)));
  ASSERT_TRUE(Eventually([&] { return app.store().PoseGraph(4) != nullptr; }));
  EXPECT_EQ(LocalIds(app.store(), 4), Range(5));
  EXPECT_TRUE(Eventually([&] { return link.unacked_messages() == 0; }));
  link.Stop();
  app.Stop();
  std::filesystem::remove_all(out);
}

// An mnode on a free port with its outputs in `out` and its state in `state`.
AppOptions WithStateDir(const std::string& out, const std::string& state) {
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = out;
  options.state_dir = state;
  return options;
}

TEST(FaultDelivery, MnodeRestartWithStateDirKeepsKeyframesAndDecisions) {
  const std::string out = TempDir("fault_restart_out_");
  const std::string state = TempDir("fault_restart_state_");
  AppOptions options = WithStateDir(out, state);
  common::MnodeLink link;
  uint16_t port = 0;
  {
    App first(options);
    ASSERT_TRUE(first.Start().ok());
    port = first.port();
    ASSERT_TRUE(link.Start("127.0.0.1", port, 1, "", {}, FastLink()).ok());
    for (uint32_t i = 0; i < 5; ++i)
      ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
    ASSERT_TRUE(link.SendPoseGraph(common::testing::MakeTestPoseGraph(1, 5)));
    ASSERT_TRUE(Eventually([&] { return link.unacked_messages() == 0; }));
    // A merge of nodes 1 and 2 decided through the command channel (as the planner does:
    // recorded as one decision, then sent).
    const common::MergeCommand to_1 = common::testing::MakeTestMerge(2);
    ASSERT_TRUE(first.RecordMerge(1, to_1, 2, common::testing::MakeTestMerge(1)).ok());
    ASSERT_TRUE(first.SendMerge(1, to_1).ok());
    first.Stop();
  }
  // While the mnode is down the enode keeps producing.
  for (uint32_t i = 5; i < 8; ++i)
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  options.listen = "127.0.0.1:" + std::to_string(port);
  App second(options);
  ASSERT_TRUE(second.Start().ok());
  EXPECT_EQ(second.restored_keyframes(), 5u);
  ASSERT_NE(second.store().PoseGraph(1), nullptr);
  EXPECT_EQ(second.overlap()->merged_pairs().count({1, 2}), 1u);
  ASSERT_TRUE(Eventually([&] { return second.store().KeyframeCount(1) >= 8; }));
  // An enode that lost its acks resends old keyframes: they are duplicates.
  for (uint32_t i = 3; i < 8; ++i)
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  ASSERT_TRUE(Eventually([&] { return link.unacked_messages() == 0; }));
  EXPECT_EQ(LocalIds(second.store(), 1), Range(8));
  link.Stop();
  second.Stop();
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(state);
}

int EdgeWeight(const App& app, uint32_t a, uint32_t b) {
  for (const auto& e : app.overlap()->stats().edges)
    if (e.a == a && e.b == b) return e.weight;
  return 0;
}

// What two nodes' keyframes had in common before a restart is the fusion graph's evidence
// after it: the edge between the nodes weighs what it weighed, not nothing.
TEST(FaultDelivery, MnodeRestartKeepsTheOverlapsBetweenNodes) {
  const std::string out = TempDir("fault_restart_overlaps_out_");
  const std::string state = TempDir("fault_restart_overlaps_state_");
  AppOptions options = WithStateDir(out, state);
  options.merge_threshold = 100000;  // evidence only: no merge
  int weight = 0;
  uint16_t port = 0;
  {
    App first(options);
    ASSERT_TRUE(first.Start().ok());
    port = first.port();
    common::MnodeLink one, two;
    ASSERT_TRUE(one.Start("127.0.0.1", port, 1, "", {}, FastLink()).ok());
    ASSERT_TRUE(two.Start("127.0.0.1", port, 2, "", {}, FastLink()).ok());
    // The same place seen by both nodes: one sample keyframe under two ids.
    const common::Keyframe seen = common::testing::MakeTestKeyframe(1, 5, 320, 240, 80);
    common::Keyframe seen_by_two = seen;
    seen_by_two.id = {2, 5};
    ASSERT_TRUE(one.SendKeyframe(seen));
    ASSERT_TRUE(Eventually([&] { return one.unacked_messages() == 0; }));
    ASSERT_TRUE(two.SendKeyframe(seen_by_two));
    ASSERT_TRUE(Eventually([&] { return EdgeWeight(first, 1, 2) > 0; }));
    weight = EdgeWeight(first, 1, 2);
    one.Stop();
    two.Stop();
    first.Stop();
  }
  options.listen = "127.0.0.1:" + std::to_string(port);
  App second(options);
  ASSERT_TRUE(second.Start().ok());
  EXPECT_EQ(second.restored_keyframes(), 2u);
  EXPECT_EQ(second.restored_overlaps(), 1u);
  EXPECT_EQ(EdgeWeight(second, 1, 2), weight);
  second.Stop();
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(state);
}

TEST(FaultDelivery, OutboxIsBoundedByBytes) {
  common::MnodeLinkOptions options = FastLink();
  const auto kf = common::testing::MakeTestKeyframe(1, 0, 320, 240, 20);
  const size_t bytes = common::Encode({common::kProtocolVersion, 1, 1, kf})->size();
  options.outbox.max_bytes = 3 * bytes + bytes / 2;
  common::MnodeLink link;  // nobody listens on port 1: nothing is ever acknowledged
  ASSERT_TRUE(link.Start("127.0.0.1", 1, 1, "", {}, options).ok());
  for (uint32_t i = 0; i < 3; ++i)
    EXPECT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  EXPECT_FALSE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, 3, 320, 240, 20)));
  EXPECT_EQ(link.unacked_messages(), 3u);
  EXPECT_EQ(link.stats().bulk_dropped.load(), 1u);
  link.Stop();
}

}  // namespace
}  // namespace dslam::mnode
