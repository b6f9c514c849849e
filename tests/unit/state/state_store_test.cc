// The mnode's decisions.log after a crash: a torn last line (the process died writing it)
// is cut off when the store opens again, so the next decision starts on a line of its own
// and is read back, and the decisions before it are kept.
#include "mnode/state/state_store.h"

#include <gtest/gtest.h>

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
    ASSERT_TRUE(store.RecordMerge(1, MergeWith(2)).ok());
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
  ASSERT_TRUE(store.RecordMerge(3, MergeWith(1)).ok());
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

}  // namespace
}  // namespace dslam::mnode
