// End to end: one mnode and two enodes as separate processes on 127.0.0.1 replay two
// overlapping rendered sequences; the mnode orders exactly one merge, whose relative Sim(3)
// is scored against ground truth, and each node's keyframes.tum then holds both maps.
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "common/io/trajectory_io.h"
#include "experiment/ar_score.h"
#include "experiment/collab_run.h"
#include "support/output_files.h"

namespace dslam::tools {
namespace {

using dslam::testing::CountLines;

std::set<uint32_t> NodesIn(const common::Trajectory& t, const common::Trajectory& gt_a,
                           const common::Trajectory& gt_b) {
  // Keyframe timestamps tell the sequences apart (each has its own clock offset).
  std::set<uint32_t> nodes;
  for (const auto& p : t) {
    if (p.timestamp_s >= gt_a.front().timestamp_s - 1e-6 && p.timestamp_s <= gt_a.back().timestamp_s + 1e-6) nodes.insert(1);
    if (p.timestamp_s >= gt_b.front().timestamp_s - 1e-6 && p.timestamp_s <= gt_b.back().timestamp_s + 1e-6) nodes.insert(2);
  }
  return nodes;
}

TEST(CollaborativeRun, TwoEnodesMergeThroughTheMnode) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_collab";
  std::filesystem::remove_all(root);
  CollabRunOptions o;
  o.bin_dir = DSLAM_BINARY_DIR "/bin";
  o.data_dir = root + "/data";
  o.out_dir = root + "/run";
  o.seconds = 10.0;
  o.enode_extra_args = {"--ar-script", DSLAM_SOURCE_DIR "/tests/e2e/collab/cube.ar", "--ar"};
  auto run = RunCollaborative(o);
  ASSERT_TRUE(run.ok()) << run.message();
  EXPECT_EQ(run->exit_a, 0);
  EXPECT_EQ(run->exit_b, 0);
  EXPECT_EQ(run->exit_mnode, 0);
  const std::string events = o.out_dir + "/mnode/events.jsonl";
  EXPECT_EQ(CountLines(events, "\"event\": \"merge\""), 1);
  ASSERT_TRUE(run->merge.has_value()) << "no merge in " << events;

  auto score = ScoreRun(*run);
  ASSERT_TRUE(score.ok()) << score.message();
  RecordProperty("merge_translation_m", std::to_string(score->translation_m));
  RecordProperty("merge_rotation_deg", std::to_string(score->rotation_deg));
  // A correct merge (the experiments' criterion); the accuracy figures are measured
  // by dslam-experiment merge and reported, not asserted here.
  EXPECT_LT(score->rotation_deg, 5.0);
  EXPECT_LT(score->translation_m, 0.05);
  EXPECT_LT(score->scale_error, 0.05);

  auto gt_a = common::ReadTumTrajectory(run->gt_a);
  auto gt_b = common::ReadTumTrajectory(run->gt_b);
  ASSERT_TRUE(gt_a.ok() && gt_b.ok());
  // After merging, each node's keyframes.tum holds both maps.
  for (const std::string& out : {run->out_a, run->out_b}) {
    auto merged = common::ReadTumTrajectory(out + "/keyframes.tum");
    ASSERT_TRUE(merged.ok()) << merged.message();
    EXPECT_EQ(NodesIn(*merged, *gt_a, *gt_b).size(), 2u) << out;
  }
  // Both nodes drew AR frames, and each draws the other's cube where ground truth puts it
  // (the cube of cube.ar: 1 s in, at the image centre).
  for (uint32_t placer : {1u, 2u}) {
    ArPlacement p;
    p.own_keyframes = (placer == 1 ? run->out_a : run->out_b) + "/own_keyframes.tum";
    p.groundtruth = placer == 1 ? run->gt_a : run->gt_b;
    p.owner = placer;
    p.time_s = 1.0;
    p.u = 320;
    p.v = 240;
    const std::string viewer = placer == 1 ? run->out_b : run->out_a;
    auto ar = ScoreArObject(p, viewer + "/ar/objects.csv", placer == 1 ? run->gt_b : run->gt_a);
    ASSERT_TRUE(ar.ok()) << ar.message();
    RecordProperty("ar_median_px_node" + std::to_string(placer), std::to_string(ar->median_px));
    EXPECT_GT(ar->frames, 30) << "node " << placer << "'s cube is seen in too few frames";
    // The bar: node 1's cube drawn by node 2 within 3 px of where ground truth puts it
    // (measured 0.7-1.1 px). Node 2's cube in node 1's view measures 0.3-3.2 px
    // (docs/merge.md, "AR accuracy"): for it this asserts only that the cube is on the spot
    // it was placed on, within 10 px (a wrong or missing merge is tens to hundreds of pixels
    // off). Both figures are recorded.
    EXPECT_LE(ar->median_px, placer == 1 ? 3.0 : 10.0)
        << "node " << placer << "'s cube in node " << 3 - placer << "'s view; 90%: " << ar->p90_px
        << " px, max " << ar->max_px;
  }
}

}  // namespace
}  // namespace dslam::tools
