// The mnode's decisions.log after a crash: a torn last line (the process died writing it)
// is cut off when the store opens again, so the next decision starts on a line of its own
// and is read back, and the decisions before it are kept. A merge counts once its decision
// line is written, after both its commands.
#include "mnode/state/state_store.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "support/output_files.h"
#include "support/test_dir.h"

namespace dslam::mnode {
namespace {

std::string FreshDir(const std::string& name) {
  return dslam::testing::TestDir("state_store/" + name, /*fresh=*/true);
}

common::MergeCommand MergeWith(uint32_t peer) {
  common::MergeCommand c;
  c.peer_node = peer;
  c.peer_address = "127.0.0.1:7000";
  return c;
}

TEST(StateStore, DecisionAfterATornLineIsKept) {
  const std::string dir = FreshDir("torn");
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
    ASSERT_TRUE(store.RecordMerge(1, MergeWith(2), 2, MergeWith(1)).ok());
    ASSERT_TRUE(store.RecordLoop({1, 3}, {1, 9}).ok());
  }
  // The process died in the middle of its next line.
  const std::string log = dir + "/decisions.log";
  {
    std::ofstream out(log, std::ios::binary | std::ios::app);
    out << "merge 9";
  }
  StateStore store;
  ASSERT_TRUE(store.Open(dir).ok());
  ASSERT_TRUE(store.RecordLoop({1, 4}, {1, 11}).ok());
  ASSERT_TRUE(store.RecordMerge(3, MergeWith(1), 1, MergeWith(3)).ok());
  const std::string text = dslam::testing::ReadText(log);
  EXPECT_EQ(text.find("merge 9"), std::string::npos) << text;
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');

  auto state = store.Load();
  ASSERT_TRUE(state.ok()) << state.message();
  const std::vector<std::pair<common::KeyframeId, common::KeyframeId>> loops = {{{1, 3}, {1, 9}},
                                                                                {{1, 4}, {1, 11}}};
  EXPECT_EQ(state->loops, loops);
  const std::vector<std::pair<uint32_t, uint32_t>> merges = {{1, 2}, {1, 3}};
  EXPECT_EQ(state->merges, merges);
}

TEST(StateStore, AMergeIsRestoredWithBothCommandsOrNotAtAll) {
  const std::string dir = FreshDir("merge_commit");
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
    ASSERT_TRUE(store.RecordMerge(2, MergeWith(1), 1, MergeWith(2)).ok());
    common::MergeCommand moved = MergeWith(1);
    moved.peer_address = "127.0.0.1:7100";  // node 1 came back elsewhere
    ASSERT_TRUE(store.UpdateMergeCommand(2, moved).ok());
    // Never decided: not written.
    ASSERT_TRUE(store.UpdateMergeCommand(3, MergeWith(1)).ok());
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/merges/3-1.mc"));
  // The process died between the commands of a decision (nodes 3 and 4) and its line.
  {
    const std::string other = FreshDir("merge_commit_other");
    StateStore store;
    ASSERT_TRUE(store.Open(other).ok());
    ASSERT_TRUE(store.RecordMerge(3, MergeWith(4), 4, MergeWith(3)).ok());
    std::filesystem::copy_file(other + "/merges/3-4.mc", dir + "/merges/3-4.mc");
  }
  StateStore store;
  ASSERT_TRUE(store.Open(dir).ok());
  auto state = store.Load();
  ASSERT_TRUE(state.ok()) << state.message();
  const std::vector<std::pair<uint32_t, uint32_t>> merges = {{1, 2}};
  EXPECT_EQ(state->merges, merges);
  EXPECT_EQ(state->skipped_files, 0);
  ASSERT_EQ(state->merge_commands.size(), 2u);
  for (const auto& [to, command] : state->merge_commands) {
    EXPECT_TRUE(to == 1 || to == 2) << to;
    EXPECT_EQ(command.peer_node, 3 - to);
    EXPECT_EQ(command.peer_address, to == 2 ? "127.0.0.1:7100" : "127.0.0.1:7000");
  }
}

TEST(StateStore, AnIntactLogIsLeftAsItIs) {
  const std::string dir = FreshDir("intact");
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
    ASSERT_TRUE(store.RecordLoop({2, 1}, {2, 5}).ok());
  }
  const std::string before = dslam::testing::ReadText(dir + "/decisions.log");
  StateStore store;
  ASSERT_TRUE(store.Open(dir).ok());
  EXPECT_EQ(dslam::testing::ReadText(dir + "/decisions.log"), before);
  auto state = store.Load();
  ASSERT_TRUE(state.ok());
  EXPECT_EQ(state->loops.size(), 1u);
}

DetectedOverlap OverlapBetween(common::KeyframeId q, common::KeyframeId m, int points) {
  DetectedOverlap o;
  o.query = q;
  o.match = m;
  o.matches = 3 * points;
  o.inliers = points;
  o.query_from_match = common::Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                                     Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0), 1.0 / 7.0);
  o.bearing_sigma_query = 1.0 / 525.0;
  o.bearing_sigma_match = 1.0 / 707.0;
  for (int i = 0; i < points; ++i) {
    o.points_in_query.emplace_back(0.1 * i, std::sqrt(2.0) * i, 1.0 + i / 3.0);
    o.points_in_match.emplace_back(-0.1 * i, std::sqrt(3.0), 2.0 + i / 7.0);
    o.depth_sigma_query.push_back(i % 3 ? 0.01 * i : 0.0);  // 0 = unknown, kept as such
    o.depth_sigma_match.push_back(0.02 + 1e-9 * i);
  }
  return o;
}

void ExpectSameOverlap(const DetectedOverlap& a, const DetectedOverlap& b) {
  SCOPED_TRACE(a.query.ToString() + " ~ " + a.match.ToString());
  EXPECT_EQ(a.query, b.query);
  EXPECT_EQ(a.match, b.match);
  EXPECT_EQ(a.matches, b.matches);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.query_from_match.ToMatrix(), b.query_from_match.ToMatrix());  // to the bit
  EXPECT_EQ(a.bearing_sigma_query, b.bearing_sigma_query);
  EXPECT_EQ(a.bearing_sigma_match, b.bearing_sigma_match);
  EXPECT_EQ(a.points_in_query, b.points_in_query);
  EXPECT_EQ(a.points_in_match, b.points_in_match);
  EXPECT_EQ(a.depth_sigma_query, b.depth_sigma_query);
  EXPECT_EQ(a.depth_sigma_match, b.depth_sigma_match);
}

// What a store opened again on `dir` reads back, compared with `expected`.
void ExpectOverlapsAfterReopening(const std::string& dir, const std::vector<DetectedOverlap>& expected,
                                  StateStore* store) {
  ASSERT_TRUE(store->Open(dir).ok());
  auto state = store->Load();
  ASSERT_TRUE(state.ok()) << state.message();
  ASSERT_EQ(state->overlaps.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) ExpectSameOverlap(state->overlaps[i], expected[i]);
}

// The overlaps between nodes come back exactly as found (a restarted mnode's fusion graph
// pools them again); loop closures within one node are not kept there, and each loop line
// keeps its command's inliers.
TEST(StateStore, OverlapsBetweenNodesRoundTrip) {
  const std::string dir = FreshDir("overlaps");
  const DetectedOverlap first = OverlapBetween({2, 5}, {1, 3}, 40);
  const DetectedOverlap second = OverlapBetween({1, 9}, {2, 6}, 3);
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
    ASSERT_TRUE(store.RecordOverlaps({first, OverlapBetween({1, 7}, {1, 2}, 30)}).ok());
    ASSERT_TRUE(store.RecordOverlaps({second}).ok());
    ASSERT_TRUE(store.RecordLoop({1, 9}, {2, 6}, 17).ok());
  }
  StateStore store;
  ExpectOverlapsAfterReopening(dir, {first, second}, &store);
  auto state = store.Load();
  ASSERT_TRUE(state.ok());
  EXPECT_EQ(state->loop_inliers, std::vector<int>{17});
}

// A crash in the middle of appending overlaps leaves a torn record: it is ignored on load and
// cut off on open, so the records before it and those appended after it are all read back.
TEST(StateStore, ATornOverlapRecordIsCutOffAndLaterOnesAreKept) {
  const std::string dir = FreshDir("overlaps_torn");
  const DetectedOverlap first = OverlapBetween({2, 5}, {1, 3}, 20);
  const DetectedOverlap later = OverlapBetween({2, 8}, {1, 6}, 12);
  std::string whole;
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
    ASSERT_TRUE(store.RecordOverlaps({first}).ok());
    const std::string before = dslam::testing::ReadText(dir + "/overlaps.bin");
    ASSERT_TRUE(store.RecordOverlaps({OverlapBetween({2, 7}, {1, 4}, 25)}).ok());
    whole = dslam::testing::ReadText(dir + "/overlaps.bin");
    // The second record never reached the disk whole.
    const size_t torn = before.size() + (whole.size() - before.size()) / 2;
    std::filesystem::resize_file(dir + "/overlaps.bin", torn);
  }
  {
    StateStore store;
    ExpectOverlapsAfterReopening(dir, {first}, &store);
    ASSERT_TRUE(store.RecordOverlaps({later}).ok());
  }
  StateStore store;
  ExpectOverlapsAfterReopening(dir, {first, later}, &store);
}

// A decisions.log written before loop lines carried inliers reads them as 0.
TEST(StateStore, LoopLinesWithoutInliersReadAsZero) {
  const std::string dir = FreshDir("old_loops");
  {
    StateStore store;
    ASSERT_TRUE(store.Open(dir).ok());
  }
  {
    std::ofstream out(dir + "/decisions.log", std::ios::binary | std::ios::app);
    out << "loop " << common::KeyframeId{1, 3}.Packed() << " " << common::KeyframeId{2, 4}.Packed() << "\n";
  }
  StateStore store;
  ASSERT_TRUE(store.Open(dir).ok());
  auto state = store.Load();
  ASSERT_TRUE(state.ok());
  ASSERT_EQ(state->loops.size(), 1u);
  EXPECT_EQ(state->loop_inliers, std::vector<int>{0});
}

}  // namespace
}  // namespace dslam::mnode
