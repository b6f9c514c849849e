// End to end: one enode (without its own constraint search, so every loop edge comes from
// the mnode) replays 24 s of S01-A-0, whose path returns over the places of its first
// seconds. The mnode finds the same-node overlaps and sends loop-closure commands; the
// enode inserts them (refined by direct alignment) and re-optimises, and its keyframe
// trajectory ends up more accurate than the same replay's without an mnode.
#include <filesystem>
#include <fstream>

#include <signal.h>

#include <gtest/gtest.h>

#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/process.h"
#include "support/output_files.h"

namespace dslam::tools {
namespace {

const std::string kBin = DSLAM_BINARY_DIR "/bin";

using dslam::testing::CountLines;

double KeyframeAte(const std::string& gt_path, const std::string& est_path) {
  auto gt = common::ReadTumTrajectory(gt_path);
  auto est = common::ReadTumTrajectory(est_path);
  if (!gt.ok() || !est.ok()) return 1e9;
  auto ate = common::ComputeAte(common::Associate(*gt, *est, 0.01), common::Alignment::kSim3);
  return ate.ok() ? ate->stats.rmse : 1e9;
}

TEST(LoopClosure, MnodeCommandsLowerTheKeyframeAte) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_loop";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  const std::string data = root + "/S01-A-0";
  auto render = Spawn({kBin + "/dslam-render", "--sequence", "S01-A-0", "--seconds", "24", "--out", data},
                      root + "/render.log");
  ASSERT_TRUE(render.ok()) << render.message();
  ASSERT_EQ(WaitFor(*render), 0);
  // Without the local window: this test is about the loop-closure path (mnode command ->
  // direct refinement -> pose graph). With the window the 24 s replay drifts by 0.19 mm
  // (0.01 % of the path), below what the features' loop edges resolve: measured 0.186 mm
  // alone, 0.188 mm with the loop closures (docs/enode.md, "Local window").
  const std::vector<std::string> replay = {"--dataset", data, "--format", "tum", "--calib",
                                           data + "/camera.yaml", "--no-constraints",
                                           "--window-keyframes", "0"};

  // Alone, with the keyframe rate a node joined to an mnode uses.
  std::vector<std::string> alone = {kBin + "/enode", "--out", root + "/alone", "--keyframe-interval", "1"};
  alone.insert(alone.end(), replay.begin(), replay.end());
  auto a = Spawn(alone, root + "/alone.log");
  ASSERT_TRUE(a.ok());
  ASSERT_EQ(WaitFor(*a), 0);

  const std::string address = "127.0.0.1:" + std::to_string(FreePort());
  auto mnode = Spawn({kBin + "/mnode", "--listen", address, "--out", root + "/mnode", "--no-status"},
                     root + "/mnode.log");
  ASSERT_TRUE(mnode.ok());
  std::vector<std::string> joined = {kBin + "/enode", "--node-id", "1", "--mnode", address,
                                     "--out", root + "/joined", "--linger", "5"};
  joined.insert(joined.end(), replay.begin(), replay.end());
  auto j = Spawn(joined, root + "/joined.log");
  ASSERT_TRUE(j.ok());
  EXPECT_EQ(WaitFor(*j), 0);
  Terminate(*mnode);

  EXPECT_GE(CountLines(root + "/mnode/events.jsonl", "loop"), 1) << "no loop closure ordered";
  EXPECT_GE(CountLines(root + "/joined.log", "refined by direct alignment"), 1)
      << "no loop closure reached the enode's pose graph";
  const double ate_alone = KeyframeAte(data + "/groundtruth.txt", root + "/alone/keyframes.tum");
  const double ate_joined = KeyframeAte(data + "/groundtruth.txt", root + "/joined/keyframes.tum");
  RecordProperty("keyframe_ate_alone_m", std::to_string(ate_alone));
  RecordProperty("keyframe_ate_with_loop_closures_m", std::to_string(ate_joined));
  // The bar: the ATE drops. Measured 0.915 -> 0.662 mm with 600 full SIFT per
  // keyframe on the wire, 0.915 -> 0.867 mm with the compact 300 x 3-bit features
  // (docs/protocol.md), which find fewer loop closures.
  EXPECT_LT(ate_joined, ate_alone) << "with the mnode's loop closures " << ate_joined << " m, alone "
                                   << ate_alone << " m";
}

}  // namespace
}  // namespace dslam::tools
