// End-to-end replays of the enode's pipeline (all threads) on the real sequences in
// /work/shared/data: KITTI 07 frames 0-44 must be tracked with a small ATE after Sim(3)
// alignment; the static EuRoC snippet must be refused cleanly; bad input is an error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "common/camera/calibration_io.h"
#include "common/geometry/umeyama.h"
#include "common/io/trajectory_io.h"
#include "common/wire/map_file.h"
#include "enode/app.h"
#include "enode/pipeline/mapping_stage.h"
#include "experiment/collab_run.h"
#include "support/distorted_sequence.h"
#include "support/output_files.h"
#include "support/rendered_sequence.h"

namespace dslam::enode {
namespace {

const std::string kData = "/work/shared/data";

std::string TempDir(const std::string& name) {
  const std::string d = std::string(DSLAM_BINARY_DIR) + "/test_out/" + name;
  std::filesystem::remove_all(d);
  return d;
}

double AlignedRmse(const common::Trajectory& gt, const common::Trajectory& est, int* matched) {
  std::vector<Eigen::Vector3d> src, dst;
  for (const common::StampedPose& e : est)
    for (const common::StampedPose& g : gt)
      if (std::abs(g.timestamp_s - e.timestamp_s) < 1e-3) {
        src.push_back(e.world_from_cam.translation);
        dst.push_back(g.world_from_cam.translation);
        break;
      }
  *matched = static_cast<int>(src.size());
  common::Result<common::Sim3d> a = common::AlignUmeyama(src, dst, /*estimate_scale=*/true);
  if (!a.ok()) return 1e9;
  double s = 0.0;
  for (size_t i = 0; i < src.size(); ++i) s += (*a * src[i] - dst[i]).squaredNorm();
  return std::sqrt(s / src.size());
}

// `file` of a finished run (frames.tum, keyframes.tum) against `seq`'s ground truth:
// `poses` of them matched, ATE (Sim(3)-aligned) within `fraction` of the path.
void ExpectAteWithin(const AppOptions& o, const std::string& seq, const std::string& file,
                     int poses, double fraction) {
  auto est = common::ReadTumTrajectory(o.out + "/" + file);
  auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
  ASSERT_TRUE(est.ok() && gt.ok());
  int matched = 0;
  const double rmse = AlignedRmse(*gt, *est, &matched);
  EXPECT_EQ(matched, poses);
  const double length = tools::PathLength(*gt);
  EXPECT_LT(rmse, fraction * length) << file << " ATE RMSE (m) " << rmse << ", path " << length;
}

// A replay of `seq` with the defaults, outputs in test_out/`out`.
AppOptions Replay(const std::string& seq, const std::string& format, const std::string& calib,
                  const std::string& out) {
  AppOptions o;
  o.dataset = seq;
  o.format = format;
  o.calib = seq + "/" + calib;
  o.out = TempDir(out);
  return o;
}

TEST(EnodeReplayTest, KittiFirst45FramesTrackedAccurately) {
  const std::string seq = kData + "/kitti07_0-99";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o = Replay(seq, "kitti", "calib.txt", "kitti45");
  o.last = 44;
  ASSERT_EQ(RunApp(o), kExitOk);
  for (const char* f : {"frames.tum", "keyframes.tum", "map.ply", "stats.json"})
    EXPECT_TRUE(std::filesystem::exists(o.out + "/" + f)) << f;
  auto est = common::ReadTumTrajectory(o.out + "/frames.tum");
  auto gt = common::ReadKittiPoses(seq + "/poses.txt", seq + "/times.txt");
  ASSERT_TRUE(est.ok()) << est.message();
  ASSERT_TRUE(gt.ok()) << gt.message();
  int matched = 0;
  const double rmse = AlignedRmse(*gt, *est, &matched);
  // Every frame has a pose (those before the two-view start are tracked afterwards).
  EXPECT_GE(matched, 44);
  double length = 0.0;
  for (size_t i = 1; i < 45 && i < gt->size(); ++i)
    length += ((*gt)[i].world_from_cam.translation - (*gt)[i - 1].world_from_cam.translation).norm();
  // The bar is 2% of the path length (about 15 m).
  EXPECT_LT(rmse, 0.02 * length) << "ATE RMSE (m) over " << matched << " frames, path " << length;
  // The car accelerates from rest into a turn while the two-view start waits for parallax:
  // where a replayed frame's pose interpolated along the two-view motion is too far off, the
  // motion of the frame before holds, and no frame needs the tracker's hypotheses (without
  // that second guess, 4 did).
  EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "hypothesis_frames"), 0);
}

// A KITTI-layout run that used `frames` frames from o.first on: every one tracked, in one
// map, within 1.5 % of the path driven over the frames used.
void ExpectEveryFrameTrackedInOneMap(const AppOptions& o, const std::string& seq, int frames) {
  const std::string stats = o.out + "/stats.json";
  EXPECT_EQ(testing::JsonInt(stats, "frames_in"), frames);
  EXPECT_EQ(testing::JsonInt(stats, "frames"), frames);
  EXPECT_EQ(testing::JsonInt(stats, "submaps"), 0);
  auto est = common::ReadTumTrajectory(o.out + "/frames.tum");
  auto gt = common::ReadKittiPoses(seq + "/poses.txt", seq + "/times.txt");
  ASSERT_TRUE(est.ok() && gt.ok());
  int matched = 0;
  const double rmse = AlignedRmse(*gt, *est, &matched);
  EXPECT_EQ(matched, frames);
  const size_t first = static_cast<size_t>(o.first);
  const size_t end = std::min(gt->size(), first + static_cast<size_t>(frames - 1) * o.stride + 1);
  ASSERT_LT(first, end);
  const double length = tools::PathLength(common::Trajectory(gt->begin() + first, gt->begin() + end));
  EXPECT_LT(rmse, 0.015 * length) << "ATE RMSE (m) over " << matched << " frames, path " << length;
}

// Every third frame (3.3 Hz): the first turn at 4-6 deg and 1.7 m per frame. Every used
// frame is tracked, in one map, within 1.5 % of the path (DSO does not initialise here).
TEST(EnodeReplayTest, KittiAtStride3EveryFrameTrackedInOneMap) {
  const std::string seq = kData + "/kitti07_0-99";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o = Replay(seq, "kitti", "calib.txt", "kitti_stride3");
  o.stride = 3;
  ASSERT_EQ(RunApp(o), kExitOk);
  ExpectEveryFrameTrackedInOneMap(o, seq, 34);
}

// The highway at every third frame (3.3 Hz, about 2.6 m per frame, another calibration):
// the corners leave the view before the two-view start's 2 deg; starting at 1.5 deg once
// they leave, every frame is tracked in one map (before: 5 of 17, 6.9 % of the path).
TEST(EnodeReplayTest, HighwayAtStride3EveryFrameTrackedInOneMap) {
  const std::string seq = kData + "/kitti_highway_0-50";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o = Replay(seq, "kitti", "calib.txt", "highway_stride3");
  o.stride = 3;
  ASSERT_EQ(RunApp(o), kExitOk);
  ExpectEveryFrameTrackedInOneMap(o, seq, 17);
}

// KITTI 07 from frame 40: forward driving at 0.5-0.8 m per frame from the first frame on.
// A start from corners 25 frames apart let the map's scale grow 2.3x by frame 99 (3.6 %
// of the segment's path); the earlier start keeps it within 1.5 %.
TEST(EnodeReplayTest, KittiStartingOnTheStraightStaysInScale) {
  const std::string seq = kData + "/kitti07_0-99";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o = Replay(seq, "kitti", "calib.txt", "kitti_from40");
  o.first = 40;
  ASSERT_EQ(RunApp(o), kExitOk);
  ExpectEveryFrameTrackedInOneMap(o, seq, 60);
}

// Asynchronous mapping with the frames as fast as tracking takes them (mapping always
// behind, the hardest case of a live camera on a slow machine): tracking waits for the
// keyframe it asked for instead of following the turn out of the old one's view. Every
// frame tracked, one map, within 1.5 % of the path (before: 36 of 100 tracked, a sub-map).
TEST(EnodeReplayTest, KittiAsynchronousEveryFrameTrackedInOneMap) {
  const std::string seq = kData + "/kitti07_0-99";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o = Replay(seq, "kitti", "calib.txt", "kitti_async");
  o.deterministic = false;
  ASSERT_EQ(RunApp(o), kExitOk);
  ExpectEveryFrameTrackedInOneMap(o, seq, 100);
}

// Fast pans (30 deg away and back in 0.6 s, up to 5.2 deg per frame at 30 fps): no frame
// lost, ATE within 0.2 % of the path.
TEST(EnodeReplayTest, FastPansAreTrackedWithoutLoss) {
  const std::string seq = testing::RenderedSequence("S01-A-PAN", 10.0, 30.0);
  const AppOptions o = Replay(seq, "tum", "camera.yaml", "fast_pans");
  ASSERT_EQ(RunApp(o), kExitOk);
  const std::string stats = o.out + "/stats.json";
  EXPECT_EQ(testing::JsonInt(stats, "frames"), 300);
  EXPECT_EQ(testing::JsonInt(stats, "tracking_lost"), 0);
  ExpectAteWithin(o, seq, "frames.tum", 300, 0.002);
}

// Constraint search leaves the keyframes the local window related a keyframe with (its
// anchors and theirs, the same chain) to the window: the pans' pose graph has edges across
// the revisits only. With --window-constraints the near ones come back.
TEST(EnodeReplayTest, ConstraintEdgesSkipWhatTheWindowRelated) {
  const std::string seq = testing::RenderedSequence("S01-A-PAN", 10.0, 30.0);
  const int related = MappingStageOptions().WindowRelated();
  ASSERT_GT(related, 0);
  // Keyframe pairs of the saved pose graph that are not consecutive: their least and
  // greatest distance in keyframes.
  auto gaps = [&](bool window_constraints, const std::string& out) {
    AppOptions o = Replay(seq, "tum", "camera.yaml", out);
    o.node_id = 1;
    o.save_map = o.out + "/map.dslam";
    o.window_constraints = window_constraints;
    EXPECT_EQ(RunApp(o), kExitOk);
    EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "tracking_lost"), 0);
    common::Result<common::SavedMap> map = common::ReadMapFile(o.save_map);
    EXPECT_TRUE(map.ok()) << map.message();
    std::pair<int, int> range{1 << 30, 0};
    if (!map.ok()) return range;
    for (const common::PoseGraphEdge& e : map->pose_graph.edges) {
      EXPECT_EQ(e.from.node, e.to.node);  // one chain: no sub-map
      const int gap = std::abs(static_cast<int>(e.from.local) - static_cast<int>(e.to.local));
      if (gap <= 1) continue;  // odometry
      range = {std::min(range.first, gap), std::max(range.second, gap)};
    }
    return range;
  };
  const auto skipping = gaps(false, "window_related_skipped");
  EXPECT_GT(skipping.first, related);
  EXPECT_GT(skipping.second, 2 * related);  // the revisits keep their edges
  const auto all = gaps(true, "window_related_kept");
  EXPECT_LE(all.first, related);
}

// The same pans at 10 Hz (every 3rd frame: 7.5-15 deg a frame, half the view new each
// time). The hypothesis search used to take a pose 45 deg off there, one whose alignment
// had slid 51-57 deg from its start and scored better with more points kept inside the
// view; the map then went on from it, no frame lost (keyframes 14 % of the path off). As
// `enode` runs without --mnode: no keyframe interval (with the mnode's 1 s one the second
// pan still goes wrong, docs/enode.md "Unfinished").
TEST(EnodeReplayTest, FastPansAtTenHertzAreTrackedWithoutAWrongTurn) {
  const std::string seq = testing::RenderedSequence("S01-A-PAN", 10.0, 30.0);
  AppOptions o = Replay(seq, "tum", "camera.yaml", "fast_pans_10hz");
  o.stride = 3;
  o.tracking.keyframe_max_interval_s = 0;
  ASSERT_EQ(RunApp(o), kExitOk);
  EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "frames"), 100);
  auto est = common::ReadTumTrajectory(o.out + "/keyframes.tum");
  auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
  ASSERT_TRUE(est.ok() && gt.ok());
  int matched = 0;
  const double rmse = AlignedRmse(*gt, *est, &matched);
  EXPECT_EQ(matched, static_cast<int>(est->size()));
  const double length = tools::PathLength(*gt);
  EXPECT_LT(rmse, 0.002 * length) << "ATE RMSE (m) " << rmse << ", path " << length;
}

// A half turn through a wide, short image (KITTI's 1226x370 at a 63 x 21 deg view): there
// the tracked rotation drifts by a few thousandths of a degree a frame, the depth filter
// turns that into a scale drift along the turn (3 % of the path with the window held to the
// filter's variances, `--window-prior-scale 1 --no-window-depth-field`). With the prior
// loosened and the window's changes carried to the whole depth map (the defaults) the run
// is as good as with the true rotation given to mapping.
TEST(EnodeReplayTest, WideTurnWithTheWindowsDepthFieldKeepsItsScale) {
  const std::string seq =
      testing::RenderedSequence("S01-D-TURN", 10.0, 30.0, /*vignetting=*/false, 1226, 370);
  AppOptions o = Replay(seq, "tum", "camera.yaml", "wide_turn_field");
  o.tracking.initializer.min_parallax_deg = 1.5;
  ASSERT_EQ(RunApp(o), kExitOk);
  EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "frames"), 300);
  ExpectAteWithin(o, seq, "frames.tum", 300, 0.002);
}

// The same fast pans through a lens that darkens the corners by 35 % (dslam-render
// --vignetting): with --vignette the node learns the fall-off while tracking and divides it
// out. Without learning (the default) the pans cost 9x the error (2.1 mm against 0.22 mm over 0.42 m
// of path); with it 0.45 mm, within 0.2 % of the path as without vignetting.
// `seq` replayed twice, without and with what `learn` switches on (outputs in
// test_out/`name`_ignored and `name`_learnt; `check` looks at each finished run): frames.tum
// matches all 300 poses both times, and learnt it is within 0.2 % of the path and under half
// the error of the run without.
void ExpectLearningHelps(const std::string& seq, const std::string& name,
                         const std::function<void(AppOptions*, bool)>& learn,
                         const std::function<void(const AppOptions&, bool)>& check) {
  auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok());
  const double length = tools::PathLength(*gt);
  double rmse[2] = {0, 0};
  for (int learnt = 0; learnt < 2; ++learnt) {
    AppOptions o = Replay(seq, "tum", "camera.yaml", name + (learnt ? "_learnt" : "_ignored"));
    learn(&o, learnt == 1);
    ASSERT_EQ(RunApp(o), kExitOk);
    check(o, learnt == 1);
    auto est = common::ReadTumTrajectory(o.out + "/frames.tum");
    ASSERT_TRUE(est.ok());
    int matched = 0;
    rmse[learnt] = AlignedRmse(*gt, *est, &matched);
    EXPECT_EQ(matched, 300);
  }
  EXPECT_LT(rmse[1], 0.002 * length) << "learnt: ATE RMSE (m) " << rmse[1] << ", path " << length;
  EXPECT_LT(rmse[1], 0.5 * rmse[0]) << "learnt " << rmse[1] << " m, ignored " << rmse[0] << " m";
}

TEST(EnodeReplayTest, FastPansThroughAVignettingLensAreTrackedAccurately) {
  ExpectLearningHelps(
      testing::RenderedSequence("S01-A-PAN", 10.0, 30.0, /*vignetting=*/true), "vignetting",
      [](AppOptions* o, bool learn) { o->tracking.vignette.enabled = learn; },
      [](const AppOptions& o, bool) {
        EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "tracking_lost"), 0);
      });
}

// A lens that bends the image (radial k1 = +0.02, about what KITTI's rectified images keep)
// given a calibration without it: the node learns the term from the first frames
// (docs/enode.md, "Lens self-calibration") and tracks the turn as if it were modelled;
// without learning (--no-lens-calibration) the turn's error grows several times.
TEST(EnodeReplayTest, ALensTheCalibrationLeavesOutIsLearntFromTheFirstFrames) {
  const std::string seq = testing::RadiallyDistortedSequence(
      testing::RenderedSequence("S01-D-TURN", 10.0, 30.0, /*vignetting=*/false, 1226, 370), 0.02);
  const auto learn = [](AppOptions* o, bool on) {
    o->tracking.initializer.min_parallax_deg = 1.5;
    o->lens_calibration = on;
  };
  ExpectLearningHelps(seq, "lens", learn, [](const AppOptions& o, bool learnt) {
    const std::string stats = o.out + "/stats.json";
    EXPECT_EQ(testing::JsonInt(stats, "frames"), 300);
    if (learnt) {
      EXPECT_NEAR(testing::JsonNumber(stats, "lens_k1"), 0.02, 0.003);
      EXPECT_NE(testing::ReadText(stats).find("\"lens_applied\": true"), std::string::npos);
      // The learnt calibration is written for later runs (a live one does not learn it).
      auto calibration = common::LoadCalibration(o.out + "/calibration_learnt.yaml");
      ASSERT_TRUE(calibration.ok()) << calibration.message();
      EXPECT_NEAR(calibration->distortion[0], 0.02, 0.003);
    } else {
      EXPECT_FALSE(std::filesystem::exists(o.out + "/calibration_learnt.yaml"));
    }
  });
}

// The lens self-calibration reads the first frames ahead and hands them to the pipeline: when
// it applies nothing (a camera that does not turn), the run is the same to the byte as
// without it, every frame delivered once and in order.
TEST(EnodeReplayTest, LensCalibrationThatAppliesNothingLeavesTheRunAsItWas) {
  const std::string seq = testing::RenderedSequence("S01-A-0", 4.0, 30.0);
  std::string frames[2];
  for (int learn = 0; learn < 2; ++learn) {
    AppOptions o = Replay(seq, "tum", "camera.yaml", learn ? "lens_nothing" : "lens_off");
    o.lens_calibration = learn == 1;
    ASSERT_EQ(RunApp(o), kExitOk);
    EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "frames"), 120);
    if (learn) {
      const std::string stats = testing::ReadText(o.out + "/stats.json");
      EXPECT_NE(stats.find("\"lens_applied\": false"), std::string::npos);
      EXPECT_NE(stats.find("needed to see the lens"), std::string::npos);
    }
    frames[learn] = testing::ReadText(o.out + "/frames.tum");
  }
  EXPECT_FALSE(frames[0].empty());
  EXPECT_EQ(frames[0], frames[1]);
}

std::string FileText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Deterministic replay with tracking and mapping overlapped (frame k tracked while frame
// k - 1 is mapped, --mapping-lag 1): the same input gives the same trajectory, to the byte,
// and as accurate as the lock-step order.
TEST(EnodeReplayTest, OverlappedMappingIsDeterministicAndAsAccurate) {
  const std::string seq = testing::RenderedSequence("S01-A-0", 4.0, 30.0);
  auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok());
  const double length = tools::PathLength(*gt);
  std::vector<std::string> runs;
  std::vector<double> errors;
  for (const int lag : {1, 1, 0}) {
    AppOptions o = Replay(seq, "tum", "camera.yaml", "overlap_" + std::to_string(runs.size()));
    o.tracking.mapping_lag = lag;
    ASSERT_EQ(RunApp(o), kExitOk);
    EXPECT_EQ(testing::JsonInt(o.out + "/stats.json", "tracking_lost"), 0);
    runs.push_back(FileText(o.out + "/frames.tum"));
    auto est = common::ReadTumTrajectory(o.out + "/frames.tum");
    ASSERT_TRUE(est.ok());
    int matched = 0;
    errors.push_back(AlignedRmse(*gt, *est, &matched));
    EXPECT_EQ(matched, 120);
  }
  ASSERT_FALSE(runs[0].empty());
  EXPECT_EQ(runs[0], runs[1]) << "two overlapped runs differ";
  EXPECT_LT(errors[0], 0.002 * length) << "overlapped ATE (m) " << errors[0];
  EXPECT_LT(errors[0], 1.5 * errors[2] + 1e-5)
      << "overlapped " << errors[0] << " m against lock-step " << errors[2] << " m";
}

TEST(EnodeReplayTest, StaticEurocRefusesToStart) {
  const std::string seq = kData + "/euroc_v101_micro";
  if (!std::filesystem::exists(seq)) GTEST_SKIP() << "no " << seq;
  AppOptions o;
  o.dataset = seq;
  o.format = "euroc";
  o.calib = seq + "/mav0/cam0/sensor.yaml";
  o.out = TempDir("euroc");
  EXPECT_EQ(RunApp(o), kExitNotInitialised);
  EXPECT_TRUE(std::filesystem::exists(o.out + "/stats.json"));
}

TEST(EnodeReplayTest, BadInputIsAnError) {
  AppOptions o;
  o.dataset = "/nonexistent/dataset";
  o.format = "tum";
  o.calib = "/nonexistent/calib.yaml";
  o.out = TempDir("bad");
  EXPECT_EQ(RunApp(o), kExitError);
  const std::string seq = kData + "/kitti07_0-99";
  if (!std::filesystem::exists(seq)) return;
  o.dataset = seq;
  o.format = "kitti";
  o.calib = seq + "/times.txt";  // not a calibration
  EXPECT_EQ(RunApp(o), kExitError);
}

// --lens-min-turn outside 0 up to the turn after which the pass stops reading is refused
// with the flag's name, before any frame is read.
TEST(EnodeReplayTest, ALensTurnOutsideItsRangeIsRefused) {
  AppOptions o = Replay("/some/dataset", "tum", "camera.yaml", "lens_turn");
  EXPECT_TRUE(o.Check().ok()) << o.Check().message();
  for (double turn : {-1.0, o.lens.enough_rotation_deg + 1.0}) {
    o.lens.min_rotation_deg = turn;
    const common::Status s = o.Check();
    EXPECT_FALSE(s.ok()) << turn;
    EXPECT_NE(s.message().find("--lens-min-turn"), std::string::npos) << s.message();
  }
  o.lens.min_rotation_deg = 0.0;
  EXPECT_TRUE(o.Check().ok()) << o.Check().message();
}

}  // namespace
}  // namespace dslam::enode
