// End to end with ORB keyframe features (enode --descriptor orb): one mnode and two enodes
// as separate processes on 127.0.0.1 replay the two overlapping rendered sequences of
// collab_e2e_test (8 s of each). The mnode indexes each node's keyframes by the descriptors they carry
// (FLANN LSH for ORB), orders exactly one merge, and the merged maps' relative Sim(3) is
// correct against ground truth. docs/descriptors.md compares ORB with SIFT.
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "common/io/trajectory_io.h"
#include "common/wire/keyframe_file.h"
#include "experiment/collab_run.h"
#include "support/output_files.h"

namespace dslam::tools {
namespace {

using dslam::testing::CountLines;

// Keyframe timestamps tell the sequences apart (each has its own clock offset).
std::set<int> SequencesIn(const common::Trajectory& t, const common::Trajectory& gt_a,
                          const common::Trajectory& gt_b) {
  std::set<int> found;
  for (const auto& p : t) {
    if (p.timestamp_s >= gt_a.front().timestamp_s - 1e-6 && p.timestamp_s <= gt_a.back().timestamp_s + 1e-6)
      found.insert(1);
    if (p.timestamp_s >= gt_b.front().timestamp_s - 1e-6 && p.timestamp_s <= gt_b.back().timestamp_s + 1e-6)
      found.insert(2);
  }
  return found;
}

TEST(CollaborativeRunOrb, TwoOrbEnodesMergeThroughTheMnode) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_orb";
  std::filesystem::remove_all(root);
  CollabRunOptions o;
  o.bin_dir = DSLAM_BINARY_DIR "/bin";
  o.data_dir = root + "/data";
  o.out_dir = root + "/run";
  // 8 s instead of collab_e2e_test's 10 (the merge's evidence comes from the first 3 s):
  // rendering and replay take about 50 s on the shared 2-core machine.
  o.seconds = 8.0;
  o.enode_extra_args = {"--descriptor", "orb"};
  o.per_node_args = {{"--dump-keyframes", root + "/dkf1"}, {"--dump-keyframes", root + "/dkf2"}};
  auto run = RunCollaborative(o);
  ASSERT_TRUE(run.ok()) << run.message();
  EXPECT_EQ(run->exit_a, 0);
  EXPECT_EQ(run->exit_b, 0);
  EXPECT_EQ(run->exit_mnode, 0);

  // The keyframes carry ORB descriptors (32 bytes each), and the mnode matched them: no
  // keyframe was left unindexed for its type.
  for (const std::string& dir : {root + "/dkf1", root + "/dkf2"}) {
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      auto kf = common::ReadKeyframeFile(e.path().string());
      ASSERT_TRUE(kf.ok()) << kf.message();
      ++files;
      EXPECT_EQ(kf->descriptor_type, common::DescriptorType::kOrb) << e.path();
      if (!kf->features.empty()) {
        EXPECT_EQ(kf->descriptors.cols, 32) << e.path();
        EXPECT_EQ(kf->descriptors.type(), CV_8UC1) << e.path();
      }
    }
    EXPECT_GE(files, 5) << dir;
  }
  EXPECT_EQ(CountLines(o.out_dir + "/mnode.log", "has other descriptors"), 0);

  const std::string events = o.out_dir + "/mnode/events.jsonl";
  EXPECT_EQ(CountLines(events, "\"event\": \"merge\""), 1);
  ASSERT_TRUE(run->merge.has_value()) << "no merge in " << events;
  auto score = ScoreRun(*run);
  ASSERT_TRUE(score.ok()) << score.message();
  RecordProperty("merge_translation_m", std::to_string(score->translation_m));
  RecordProperty("merge_rotation_deg", std::to_string(score->rotation_deg));
  // A correct merge (the experiments' criterion, as collab_e2e_test asserts for SIFT).
  EXPECT_LT(score->rotation_deg, 5.0);
  EXPECT_LT(score->translation_m, 0.05);
  EXPECT_LT(score->scale_error, 0.05);

  auto gt_a = common::ReadTumTrajectory(run->gt_a);
  auto gt_b = common::ReadTumTrajectory(run->gt_b);
  ASSERT_TRUE(gt_a.ok() && gt_b.ok());
  for (const std::string& out : {run->out_a, run->out_b}) {
    auto merged = common::ReadTumTrajectory(out + "/keyframes.tum");
    ASSERT_TRUE(merged.ok()) << merged.message();
    EXPECT_EQ(SequencesIn(*merged, *gt_a, *gt_b).size(), 2u) << out;
  }
}

}  // namespace
}  // namespace dslam::tools
