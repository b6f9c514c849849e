// End to end with three enodes (separate processes) and one mnode: S01-A-P20 and S01-A-0
// share most of their view, S01-B-0 overlaps both. Two merges join the three maps, however
// the mnode orders them (a node merged into an already merged pair, or a chain A-B then
// B-C); afterwards every node's keyframes.tum holds all three maps in its own frame, and
// that joined trajectory is accurate against the three ground truths.
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/collab_run.h"
#include "support/output_files.h"

namespace dslam::tools {
namespace {

using dslam::testing::CountLines;

TEST(CollaborativeRun, ThreeEnodesEndUpInOneMap) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_three";
  std::filesystem::remove_all(root);
  CollabRunOptions o;
  o.bin_dir = DSLAM_BINARY_DIR "/bin";
  o.data_dir = root + "/data";
  o.out_dir = root + "/run";
  o.sequence_a = "S01-A-P20";
  o.sequence_b = "S01-B-0";
  o.sequence_c = "S01-A-0";
  o.seconds = 10.0;
  auto run = RunCollaborative(o);
  ASSERT_TRUE(run.ok()) << run.message();
  EXPECT_EQ(run->exit_a, 0);
  EXPECT_EQ(run->exit_b, 0);
  EXPECT_EQ(run->exit_c, 0);
  EXPECT_GE(CountLines(run->events, "\"event\": \"merge\""), 2) << run->events;

  std::vector<common::Trajectory> gts;
  for (const std::string& g : {run->gt_a, run->gt_b, run->gt_c}) {
    auto gt = common::ReadTumTrajectory(g);
    ASSERT_TRUE(gt.ok()) << gt.message();
    gts.push_back(*gt);
  }
  common::Trajectory combined;
  double length = 0;
  for (const auto& g : gts) {
    combined.insert(combined.end(), g.begin(), g.end());
    length += PathLength(g);
  }
  for (const std::string& out : {run->out_a, run->out_b, run->out_c}) {
    auto merged = common::ReadTumTrajectory(out + "/keyframes.tum");
    ASSERT_TRUE(merged.ok()) << merged.message();
    // Each sequence has its own clock, so timestamps tell whose keyframe it is.
    std::set<int> maps;
    for (const auto& p : *merged)
      for (int k = 0; k < 3; ++k)
        if (p.timestamp_s >= gts[k].front().timestamp_s - 1e-6 &&
            p.timestamp_s <= gts[k].back().timestamp_s + 1e-6)
          maps.insert(k);
    EXPECT_EQ(maps.size(), 3u) << out << "/keyframes.tum lacks a map";
    auto ate = common::ComputeAte(common::Associate(combined, *merged, 0.01), common::Alignment::kSim3);
    ASSERT_TRUE(ate.ok()) << ate.message();
    RecordProperty("merged_ate_m_" + std::filesystem::path(out).filename().string(),
                   std::to_string(ate->stats.rmse));
    // The bar of the seed's Experiment II: 1% of the combined trajectory length.
    EXPECT_LT(ate->stats.rmse, 0.01 * length) << out << ": " << ate->stats.rmse << " m over " << length << " m";
  }
}

}  // namespace
}  // namespace dslam::tools
