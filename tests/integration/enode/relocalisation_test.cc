// Relocalisation in the full enode pipeline on a rendered sequence with a gap: the replay
// jumps from t = 10 s to t = 24.5 s, to a place 15 cm from where the camera was but mapped
// in the first seconds. Without relocalisation, tracking converges to a wrong pose there and
// a keyframe is built on it; with it, the frame is relocalised against the early keyframe
// and the trajectory stays accurate. The second case covers the lens for a moment first
// (black frames, which no keyframe may be made from).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "common/geometry/umeyama.h"
#include "common/io/trajectory_io.h"
#include "enode/app.h"
#include "support/gap_sequence.h"
#include "support/rendered_sequence.h"
#include "support/output_files.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

const std::string kRoot = std::string(DSLAM_BINARY_DIR) + "/test_out/relocalisation";

// S01-A-0, 32 s at 15 fps (shared with the other tests that replay it).
std::string Rendered() { return testing::RenderedSequence("S01-A-0", 32.0, 15.0); }

// A TUM folder replaying [0, 10) s, `black` black frames, then [24.5, 32) s.
std::string MakeGapSequence(const std::string& name, int black) {
  return testing::GapSequence(Rendered(), kRoot + "/" + name, 10.0, black, 15.0, 24.5);
}

using dslam::testing::JsonInt;

struct Score {
  double rmse = 1e9, length = 0.0;
  int matched = 0;
};

Score ScoreFrames(const std::string& seq, const std::string& out) {
  Score s;
  auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
  auto est = common::ReadTumTrajectory(out + "/frames.tum");
  if (!gt.ok() || !est.ok()) return s;
  std::vector<Eigen::Vector3d> src, dst;
  for (const common::StampedPose& e : *est)
    for (const common::StampedPose& g : *gt)
      if (std::abs(g.timestamp_s - e.timestamp_s) < 1e-3) {
        src.push_back(e.world_from_cam.translation);
        dst.push_back(g.world_from_cam.translation);
        break;
      }
  s.matched = static_cast<int>(src.size());
  for (size_t i = 1; i < dst.size(); ++i) s.length += (dst[i] - dst[i - 1]).norm();
  const auto a = common::AlignUmeyama(src, dst, /*estimate_scale=*/true);
  if (!a.ok()) return s;
  double sum = 0.0;
  for (size_t i = 0; i < src.size(); ++i) sum += (*a * src[i] - dst[i]).squaredNorm();
  s.rmse = std::sqrt(sum / src.size());
  return s;
}

AppOptions Options(const std::string& seq, const std::string& out) {
  AppOptions o;
  o.dataset = seq;
  o.format = "tum";
  o.calib = seq + "/camera.yaml";
  o.out = out;
  return o;
}

// 150 frames before the gap and 113 after it.
constexpr int kFramesAfterGap = 113;

TEST(RelocalisationTest, JumpToAMappedPlaceIsRelocalised) {
  const std::string seq = MakeGapSequence("jump", 0);
  const AppOptions o = Options(seq, kRoot + "/jump_out");
  ASSERT_EQ(RunApp(o), kExitOk);
  EXPECT_GE(JsonInt(o.out + "/stats.json", "relocalisations"), 1);
  // Every attempt saw all keyframes mapping had handed on: none waited for keyframes that
  // were still in the local window (which stalled each attempt for relocalise_wait_s).
  EXPECT_EQ(JsonInt(o.out + "/stats.json", "relocalise_waits_timed_out"), 0);
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GE(s.matched, 150 + kFramesAfterGap - 2);
  // The bar for the enode on rendered data: 0.5% of the path.
  EXPECT_LT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

TEST(RelocalisationTest, WithoutRelocalisationTheJumpCorruptsTheMap) {
  // The same replay with relocalisation off: the counterfactual that makes the test above
  // meaningful.
  const std::string seq = MakeGapSequence("jump_norelo", 0);
  AppOptions o = Options(seq, kRoot + "/jump_norelo_out");
  o.relocalise = false;
  ASSERT_EQ(RunApp(o), kExitOk);
  EXPECT_EQ(JsonInt(o.out + "/stats.json", "relocalisations"), 0);
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

TEST(RelocalisationTest, CoveredLensThenJumpIsRelocalised) {
  const std::string seq = MakeGapSequence("covered", 10);
  const AppOptions o = Options(seq, kRoot + "/covered_out");
  ASSERT_EQ(RunApp(o), kExitOk);
  EXPECT_GE(JsonInt(o.out + "/stats.json", "relocalisations"), 1);
  EXPECT_EQ(JsonInt(o.out + "/stats.json", "relocalise_waits_timed_out"), 0);
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GE(s.matched, 150 + kFramesAfterGap - 2);
  EXPECT_LT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

}  // namespace
}  // namespace dslam::enode

namespace dslam::enode {
namespace {

// A 3 s covered lens (longer than --submap-after-lost's 2 s): the node starts sub-map 1.1
// by a new two-view initialisation behind the cover, and constraint search joins it to the
// first map. No frame under the cover is tracked or becomes a keyframe, and every frame
// after it ends up in the first map's frame, as accurate as an uninterrupted run.
TEST(TrackingLoss, CoveredLensStartsASubMapThatJoinsTheMap) {
  const std::string seq = testing::GapSequence(Rendered(), kRoot + "/covered_3s", 8.0, 45, 15.0, 11.0);
  AppOptions o = Options(seq, kRoot + "/covered_3s_out");
  o.node_id = 1;
  ASSERT_EQ(RunApp(o), kExitOk);
  const std::string stats = o.out + "/stats.json";
  EXPECT_EQ(JsonInt(stats, "submaps"), 1);
  EXPECT_GE(JsonInt(stats, "submap_joins"), 1);
  EXPECT_EQ(JsonInt(stats, "detached_keyframes"), 0);
  EXPECT_GE(JsonInt(stats, "tracking_lost"), 30);  // the black frames
  auto keyframes = common::ReadTumTrajectory(o.out + "/keyframes.tum");
  ASSERT_TRUE(keyframes.ok());
  int after = 0;
  for (const auto& k : *keyframes) {
    const double t = k.timestamp_s - 1000.0;
    EXPECT_FALSE(t >= 8.0 && t < 11.0) << "keyframe under the cover at t = " << t;
    after += t >= 11.0;
  }
  EXPECT_GE(after, 3);
  // 120 frames before the cover, 315 after; a few after it go into the two-view start.
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GE(s.matched, 120 + 315 - 10);
  EXPECT_LT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

}  // namespace
}  // namespace dslam::enode

namespace dslam::enode {
namespace {

// The lens is covered from 8 s to the end: the node starts a sub-map after 2 s of loss,
// which cannot initialise on black frames. The map built before the cover stands, so the
// run succeeds (exit 0, not 3) and stats.json says that only the last sub-map is missing.
TEST(TrackingLoss, LateSubMapThatNeverInitialisesKeepsTheMap) {
  const std::string seq = testing::GapSequence(Rendered(), kRoot + "/covered_to_end", 8.0, 60, 15.0, 1e9);
  AppOptions o = Options(seq, kRoot + "/covered_to_end_out");
  o.node_id = 1;
  ASSERT_EQ(RunApp(o), kExitOk);
  const std::string stats = o.out + "/stats.json";
  EXPECT_EQ(JsonInt(stats, "submaps"), 1);
  EXPECT_GE(JsonInt(stats, "frames"), 115);  // 120 frames before the cover, a few in the start
  EXPECT_GE(JsonInt(stats, "keyframes"), 3);
  const std::string text = testing::ReadText(stats);
  EXPECT_NE(text.find("\"initialised\": true"), std::string::npos) << text;
  EXPECT_NE(text.find("\"last_submap_initialised\": false"), std::string::npos) << text;
  EXPECT_NE(text.find("\"last_submap_message\": \"sub-map not initialised"), std::string::npos) << text;
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GE(s.matched, 115);
  EXPECT_LT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

}  // namespace
}  // namespace dslam::enode
