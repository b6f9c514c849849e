// A keyframe and the pose graph that holds it reach the map journal in one sync
// (MapJournal::Append(keyframe, graph)), with the guarantee two synced records gave: read
// back whole, both are there; cut anywhere inside them (the process died mid-write), the
// journal still reads, and the node restarts from the last complete state, without a
// keyframe its graph does not hold.
#include <gtest/gtest.h>

#include <fstream>

#include "common/wire/map_file.h"
#include "support/output_files.h"
#include "support/test_dir.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

std::string Dir() { return dslam::testing::TestDir("map_journal_sync"); }

// A pose graph of node 1 holding keyframes 1:0 .. 1:(n-1).
PoseGraph GraphOf(int n) {
  PoseGraph g = testing::MakeTestPoseGraph(1, n);
  for (int i = 0; i < n; ++i) g.vertices[i].id = {1, static_cast<uint32_t>(i)};
  g.edges.clear();
  return g;
}

TEST(MapJournalSync, OneSyncPerKeyframeAndItsGraph) {
  const std::string map = Dir() + "/one.map";
  auto journal = MapJournal::Create(MapJournalPath(map), 1);
  ASSERT_TRUE(journal.ok()) << journal.message();
  const uint64_t header_syncs = (*journal)->syncs();
  for (int i = 0; i < 3; ++i) {
    const Keyframe kf = testing::MakeTestKeyframe(1, i, 160, 120, 20);
    ASSERT_TRUE((*journal)->Append(kf, GraphOf(i + 1)).ok());
    EXPECT_EQ((*journal)->syncs(), header_syncs + i + 1) << "keyframe " << i;
  }
  journal->reset();
  auto contents = ReadMapJournal(MapJournalPath(map));
  ASSERT_TRUE(contents.ok()) << contents.message();
  EXPECT_EQ(contents->keyframes.size(), 3u);
  ASSERT_TRUE(contents->pose_graph.has_value());
  EXPECT_EQ(contents->pose_graph->vertices.size(), 3u);
  EXPECT_EQ(contents->torn_bytes, 0u);
}

TEST(MapJournalSync, CutInsideTheLastPairRestartsFromTheStateBefore) {
  const std::string map = Dir() + "/cut.map";
  const std::string path = MapJournalPath(map);
  size_t before_last = 0;
  {
    auto journal = MapJournal::Create(path, 1);
    ASSERT_TRUE(journal.ok());
    ASSERT_TRUE((*journal)->Append(testing::MakeTestKeyframe(1, 0, 160, 120, 20), GraphOf(1)).ok());
    before_last = (*journal)->bytes();
    ASSERT_TRUE((*journal)->Append(testing::MakeTestKeyframe(1, 1, 160, 120, 20), GraphOf(2)).ok());
  }
  const std::string whole = dslam::testing::ReadText(path);
  const std::string cut_path = Dir() + "/cut_copy.map";
  for (size_t cut = before_last + 1; cut < whole.size(); cut += (whole.size() - before_last) / 7) {
    std::ofstream(MapJournalPath(cut_path), std::ios::binary | std::ios::trunc)
        << whole.substr(0, cut);
    auto restarted = ReadMapWithJournal(cut_path);
    ASSERT_TRUE(restarted.ok()) << cut << " bytes: " << restarted.message();
    // The second keyframe is only kept with the graph that holds it.
    ASSERT_EQ(restarted->keyframes.size(), 1u) << cut << " bytes";
    EXPECT_EQ(restarted->keyframes[0].id, (KeyframeId{1, 0}));
    EXPECT_EQ(restarted->pose_graph.vertices.size(), 1u);
  }
}

}  // namespace
}  // namespace dslam::common
