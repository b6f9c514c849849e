// End to end, a forced tracking loss: node 1 replays S01-A-P20 with its lens covered for
// 3 s (black frames) and the 3 s behind the cover cut out, node 2 replays S01-B-0, each an
// enode process beside one mnode. Node 1 gives up its lost map and starts sub-map 1.1,
// which the mnode announces as a vertex of its own; the first overlap between the two maps
// joins them again. Then every keyframe node 1 made is in the mnode's database exactly
// once, the merge with node 2 still happens, and node 1's keyframes.tum holds the keyframes
// of both of its maps in one frame.
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>

#include <gtest/gtest.h>

#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/collab_run.h"
#include "support/gap_sequence.h"
#include "support/output_files.h"
#include "support/rendered_sequence.h"

namespace dslam::tools {
namespace {

using dslam::testing::CountLines;
using dslam::testing::JsonInt;

// Keyframe ids the mnode's input module accepted from `node`, with how often each came.
std::map<std::string, int> KeyframesReceived(const std::string& mnode_log, uint32_t node) {
  std::map<std::string, int> ids;
  std::ifstream in(mnode_log);
  const std::regex accepted("\\] keyframe ([0-9.]+:[0-9]+) from node " + std::to_string(node) + " \\(");
  std::smatch m;
  for (std::string line; std::getline(in, line);)
    if (std::regex_search(line, m, accepted)) ++ids[m[1]];
  return ids;
}

TEST(Submap, ForcedTrackingLossStartsASubMapThatRejoinsAndStillMerges) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_submap";
  std::filesystem::remove_all(root);
  const std::string a = dslam::testing::RenderedSequence("S01-A-P20", 10.0, 30.0);
  CollabRunOptions o;
  o.bin_dir = DSLAM_BINARY_DIR "/bin";
  o.data_dir = root + "/data";
  o.out_dir = root + "/run";
  o.seconds = 10.0;
  o.dataset_a = dslam::testing::GapSequence(a, root + "/covered", 4.0, 90, 30.0, 7.0);
  auto run = RunCollaborative(o);
  ASSERT_TRUE(run.ok()) << run.message();
  EXPECT_EQ(run->exit_a, 0);
  EXPECT_EQ(run->exit_b, 0);
  EXPECT_EQ(run->exit_mnode, 0);

  // The loss became a sub-map, which joined node 1's first map again.
  const std::string stats = run->out_a + "/stats.json";
  EXPECT_EQ(JsonInt(stats, "submaps"), 1);
  EXPECT_GE(JsonInt(stats, "submap_joins"), 1);
  EXPECT_EQ(JsonInt(stats, "detached_keyframes"), 0);
  EXPECT_EQ(CountLines(run->events, "\"event\": \"submap\""), 1);
  EXPECT_EQ(CountLines(run->events, "\"event\": \"submap_joined\""), 1);

  // Every keyframe node 1 made reached the mnode exactly once, sub-map keyframes included.
  const auto received = KeyframesReceived(o.out_dir + "/mnode.log", 1);
  EXPECT_EQ(static_cast<int>(received.size()), JsonInt(stats, "keyframes"));
  int from_submap = 0;
  for (const auto& [id, count] : received) {
    EXPECT_EQ(count, 1) << id;
    from_submap += id.rfind("1.1:", 0) == 0;
  }
  EXPECT_GE(from_submap, 2);

  // The merge with node 2 still happens, and it is a correct one.
  EXPECT_EQ(CountLines(run->events, "\"event\": \"merge\""), 1);
  ASSERT_TRUE(run->merge.has_value());
  auto score = ScoreRun(*run);
  ASSERT_TRUE(score.ok()) << score.message();
  EXPECT_LT(score->translation_m, 0.05);
  EXPECT_LT(score->rotation_deg, 5.0);

  // Node 1's own keyframes from before and after the cover lie in one frame: scored
  // together against ground truth, within the enode's bar on rendered data (0.5 % of the
  // path).
  auto gt = common::ReadTumTrajectory(run->gt_a);
  auto own = common::ReadTumTrajectory(run->out_a + "/own_keyframes.tum");
  ASSERT_TRUE(gt.ok() && own.ok());
  int before = 0, after = 0;
  for (const auto& p : *own) {
    before += p.timestamp_s < gt->front().timestamp_s + 4.0;
    after += p.timestamp_s >= gt->front().timestamp_s + 7.0;
  }
  EXPECT_GE(before, 2);
  EXPECT_GE(after, 2);
  auto ate = common::ComputeAte(common::Associate(*gt, *own, 0.01), common::Alignment::kSim3);
  ASSERT_TRUE(ate.ok()) << ate.message();
  // The replayed path: the ground truth before and after the cut stretch.
  const double t0 = gt->front().timestamp_s;
  common::Trajectory before_cut, after_cut;
  for (const auto& p : *gt) {
    if (p.timestamp_s < t0 + 4.0) before_cut.push_back(p);
    if (p.timestamp_s >= t0 + 7.0) after_cut.push_back(p);
  }
  const double length = PathLength(before_cut) + PathLength(after_cut);
  RecordProperty("own_keyframe_ate_m", std::to_string(ate->stats.rmse));
  EXPECT_LT(ate->stats.rmse, 0.005 * length) << "ATE " << ate->stats.rmse << " m over " << length << " m";
}

}  // namespace
}  // namespace dslam::tools
