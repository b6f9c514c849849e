// Live mode end to end with the real bin/enode as a process, on a rendered sequence played
// like a camera (--camera-emulate: no camera exists on these machines): frames a slow
// tracker is not ready for are dropped and counted; SIGINT / SIGTERM stop a live run or a
// replay cleanly with every output and the map written; a second signal ends it at once; a
// camera that goes away keeps the map (exit 0); outputs that cannot be written, a device
// that is not a camera and a missing one are refused at the start (exit 1); and a --record
// of a live session replays with --format tum to a map as good as the live one.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "common/camera/calibration_io.h"
#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/process.h"
#include "support/output_files.h"
#include "support/rendered_sequence.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;
using dslam::testing::CountLines;
using dslam::testing::JsonInt;
using dslam::testing::ReadText;

const std::string kEnode = DSLAM_BINARY_DIR "/bin/enode";

// S01-A-0, 4 s at 30 fps (120 frames, 640x480, camera.yaml and groundtruth.txt beside).
std::string Rendered() { return dslam::testing::RenderedSequence("S01-A-0", 4.0, 30.0); }

std::string Root(const std::string& name) {
  const std::string d = std::string(DSLAM_BINARY_DIR) + "/test_out/enode_live/" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The enode on the emulated camera, its output in ROOT/out, its log in ROOT/enode.log.
std::vector<std::string> EmulatedCamera(const std::string& root,
                                        std::vector<std::string> extra = {}) {
  const std::string seq = Rendered();
  std::vector<std::string> argv = {kEnode,    "--camera-emulate",   seq,     "--format",   "tum",
                                   "--calib", seq + "/camera.yaml", "--out", root + "/out"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

// Runs to the end; the exit code.
int RunEnode(const std::vector<std::string>& argv, const std::string& log) {
  auto pid = Spawn(argv, log);
  EXPECT_TRUE(pid.ok()) << pid.message();
  return pid.ok() ? WaitFor(*pid) : -1;
}

// Test-side wait for a line in a log (bounded: 60 s).
bool WaitForLog(const std::string& log, const std::string& text) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    if (ReadText(log).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

std::string JsonString(const std::string& file, const std::string& key) {
  const std::string text = ReadText(file);
  const std::string k = "\"" + key + "\": \"";
  const size_t at = text.find(k);
  if (at == std::string::npos) return "";
  const size_t from = at + k.size();
  return text.substr(from, text.find('"', from) - from);
}

double FrameAte(const std::string& gt_path, const std::string& est_path) {
  auto gt = common::ReadTumTrajectory(gt_path);
  auto est = common::ReadTumTrajectory(est_path);
  if (!gt.ok() || !est.ok()) return 1e9;
  auto ate = common::ComputeAte(common::Associate(*gt, *est, 0.005), common::Alignment::kSim3);
  return ate.ok() ? ate->stats.rmse : 1e9;
}

void ExpectOutputs(const std::string& out) {
  for (const char* f : {"frames.tum", "keyframes.tum", "map.ply", "stats.json"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << out << "/" << f;
}

TEST(EnodeLive, SlowTrackingDropsFramesInsteadOfQueueingThem) {
  const std::string root = Root("drop");
  // 300 fps: ten times what tracking does on these machines.
  const int code =
      RunEnode(EmulatedCamera(root, {"--camera-emulate-fps", "300"}), root + "/enode.log");
  EXPECT_NE(code, 1) << ReadText(root + "/enode.log");  // 3 is fine: too few frames to start
  const std::string stats = root + "/out/stats.json";
  const int delivered = JsonInt(stats, "frames_delivered"),
            dropped = JsonInt(stats, "dropped_frames");
  const int frames_in = JsonInt(stats, "frames_in"), missed = JsonInt(stats, "camera_missed");
  EXPECT_GT(dropped, 0) << ReadText(stats);
  EXPECT_EQ(frames_in + dropped, delivered) << ReadText(stats);
  EXPECT_EQ(delivered + missed, 120) << ReadText(stats);  // lost at the camera or delivered
  EXPECT_NE(ReadText(stats).find("\"deterministic\": false"), std::string::npos);
}

TEST(EnodeLive, SigintStopsCleanlyWritingOutputsAndTheMap) {
  const std::string root = Root("sigint");
  const std::string log = root + "/enode.log", map = root + "/node.map";
  // Delivered at 10 fps: 12 s of input, stopped after a few.
  auto pid = Spawn(
      EmulatedCamera(root, {"--camera-emulate-fps", "10", "--node-id", "1", "--save-map", map}),
      log);
  ASSERT_TRUE(pid.ok()) << pid.message();
  ASSERT_TRUE(WaitForLog(log, "first keyframe")) << ReadText(log);
  kill(*pid, SIGINT);
  EXPECT_EQ(WaitFor(*pid), 0) << ReadText(log);
  ExpectOutputs(root + "/out");
  EXPECT_TRUE(fs::exists(map));
  EXPECT_FALSE(fs::exists(map + ".journal"));  // the map file holds everything
  EXPECT_EQ(JsonString(root + "/out/stats.json", "input_end"), "signal");
  EXPECT_LT(JsonInt(root + "/out/stats.json", "frames_delivered"), 120);
  EXPECT_GE(CountLines(log, "stopping the input"), 1);
  EXPECT_GE(CountLines(log, "map saved to"), 1);
  EXPECT_GE(CountLines(log, "[live] live:"), 1);  // the status line (a log line when not a tty)
}

TEST(EnodeLive, SigtermEndsADatasetReplayEarlyWithItsOutputs) {
  const std::string root = Root("replay_sigterm");
  const std::string seq = Rendered(), log = root + "/enode.log";
  // Paced by the timestamps (deterministic mapping all the same), so it lasts 4 s however
  // fast the machine is.
  auto pid = Spawn({kEnode, "--dataset", seq, "--format", "tum", "--calib", seq + "/camera.yaml",
                    "--out", root + "/out", "--realtime", "--deterministic"},
                   log);
  ASSERT_TRUE(pid.ok()) << pid.message();
  ASSERT_TRUE(WaitForLog(log, "first keyframe")) << ReadText(log);
  kill(*pid, SIGTERM);
  EXPECT_EQ(WaitFor(*pid), 0) << ReadText(log);
  ExpectOutputs(root + "/out");
  EXPECT_EQ(JsonString(root + "/out/stats.json", "input_end"), "signal");
  EXPECT_LT(JsonInt(root + "/out/stats.json", "frames_delivered"), 120);
}

TEST(EnodeLive, ASecondSignalEndsTheProcessAtOnce) {
  const std::string root = Root("second_signal");
  const std::string log = root + "/enode.log";
  auto pid = Spawn(EmulatedCamera(root, {"--camera-emulate-fps", "10"}), log);
  ASSERT_TRUE(pid.ok()) << pid.message();
  ASSERT_TRUE(WaitForLog(log, "first keyframe")) << ReadText(log);
  // Two different signals: both are delivered (two SIGINTs sent at once may merge into one),
  // and whichever the handler sees second ends the process with 128 + its number.
  kill(*pid, SIGINT);
  kill(*pid, SIGTERM);
  const int code = WaitFor(*pid);
  EXPECT_TRUE(code == 128 + SIGINT || code == 128 + SIGTERM) << code << "\n" << ReadText(log);
  EXPECT_FALSE(fs::exists(root + "/out/stats.json"));  // nothing written after the second
}

TEST(EnodeLive, ACameraThatGoesAwayKeepsTheMapAndExitsZero) {
  const std::string root = Root("vanish");
  const std::string log = root + "/enode.log";
  EXPECT_EQ(RunEnode(EmulatedCamera(root, {"--camera-emulate-vanish-after", "80", "--node-id", "2",
                                           "--save-map", root + "/node.map"}),
                     log),
            0)
      << ReadText(log);
  EXPECT_GE(CountLines(log, "went away: emulated camera vanished after 80 frames"), 1)
      << ReadText(log);
  ExpectOutputs(root + "/out");
  EXPECT_TRUE(fs::exists(root + "/node.map"));
  EXPECT_EQ(JsonInt(root + "/out/stats.json", "frames_delivered"), 80);
  EXPECT_EQ(JsonString(root + "/out/stats.json", "input_end"), "camera gone");
}

TEST(EnodeLive, OutputsThatCannotBeWrittenAreRefusedAtTheStart) {
  const std::string root = Root("unwritable");
  const std::string seq = Rendered();
  const std::vector<std::string> replay = {kEnode,    "--dataset",         seq, "--format", "tum",
                                           "--calib", seq + "/camera.yaml"};
  struct Case {
    std::vector<std::string> flags;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"--out", "/proc/dslam-unwritable"}, "--out /proc/dslam-unwritable"},
      {{"--out", root + "/out", "--node-id", "1", "--save-map", "/proc/dslam-unwritable/node.map"},
       "--save-map /proc/dslam-unwritable"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = replay;
    argv.insert(argv.end(), c.flags.begin(), c.flags.end());
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(RunEnode(argv, root + "/enode.log"), 1) << c.says;
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0)
        << c.says;
    EXPECT_GE(CountLines(root + "/enode.log", c.says), 1) << ReadText(root + "/enode.log");
  }
  EXPECT_EQ(
      RunEnode(EmulatedCamera(root, {"--record", "/proc/dslam-unwritable"}), root + "/enode.log"),
      1);
  EXPECT_GE(CountLines(root + "/enode.log", "--record /proc/dslam-unwritable"), 1)
      << ReadText(root + "/enode.log");
}

TEST(EnodeLive, ADeviceThatIsNotACameraOrIsMissingExitsOneWithTheReason) {
  const std::string root = Root("bad_camera");
  const std::string calib = Rendered() + "/camera.yaml", log = root + "/enode.log";
  const auto camera = [&](const std::string& device, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {kEnode, "--camera", device,       "--calib",
                                     calib,  "--out",    root + "/out"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return RunEnode(argv, log);
  };
  EXPECT_EQ(camera("/dev/null"), 1);
  EXPECT_GE(CountLines(log, "/dev/null is not a V4L2 camera"), 1) << ReadText(log);
  EXPECT_EQ(camera("/dev/dslam-no-such-camera"), 1);
  EXPECT_GE(CountLines(log, "cannot open camera /dev/dslam-no-such-camera"), 1) << ReadText(log);
  EXPECT_EQ(camera("/dev/null", {"--format", "tum"}), 1);
  EXPECT_GE(CountLines(log, "--camera replaces --dataset and --format"), 1) << ReadText(log);
  EXPECT_EQ(camera("/dev/null", {"--dataset", Rendered()}), 1);
  EXPECT_GE(CountLines(log, "mutually exclusive"), 1) << ReadText(log);
  EXPECT_EQ(camera("/dev/null", {"--camera-size", "640by480"}), 1);
  EXPECT_GE(CountLines(log, "expected WIDTHxHEIGHT"), 1) << ReadText(log);
}

TEST(EnodeLive, ACalibrationForAnotherSizeIsRefused) {
  const std::string root = Root("calib_size");
  common::PinholeCamera small;
  small.width = 320;
  small.height = 240;
  small.fx = small.fy = 262.5;
  small.cx = 159.5;
  small.cy = 119.5;
  ASSERT_TRUE(common::WriteOpenCvYaml(small, root + "/small.yaml").ok());
  std::vector<std::string> argv = EmulatedCamera(root);
  argv[6] = root + "/small.yaml";  // --calib
  EXPECT_EQ(RunEnode(argv, root + "/enode.log"), 1);
  EXPECT_GE(
      CountLines(root + "/enode.log", "calibration is for 320x240 but the camera delivers 640x480"),
      1)
      << ReadText(root + "/enode.log");
}

TEST(EnodeLive, ARecordedSessionReplaysToTheSameMap) {
  const std::string root = Root("record");
  const std::string seq = Rendered(), rec = root + "/rec";
  // At half the recorded rate (timestamps kept): a loaded machine still tracks a good part.
  ASSERT_EQ(RunEnode(EmulatedCamera(root, {"--record", rec, "--camera-emulate-fps", "15"}),
                     root + "/live.log"),
            0)
      << ReadText(root + "/live.log");
  const int delivered = JsonInt(root + "/out/stats.json", "frames_delivered");
  EXPECT_GT(delivered, 0);
  // Every delivered frame is in the recording, also the ones tracking dropped.
  EXPECT_EQ(CountLines(rec + "/rgb.txt", " rgb/"), delivered);
  EXPECT_EQ(JsonInt(root + "/out/stats.json", "recorded_frames"), delivered);
  EXPECT_TRUE(fs::exists(rec + "/camera.yaml"));

  ASSERT_EQ(RunEnode({kEnode, "--dataset", rec, "--format", "tum", "--calib", rec + "/camera.yaml",
                      "--out", root + "/replay"},
                     root + "/replay.log"),
            0)
      << ReadText(root + "/replay.log");
  EXPECT_EQ(JsonInt(root + "/replay/stats.json", "frames_in"), delivered);
  const double live_ate = FrameAte(seq + "/groundtruth.txt", root + "/out/frames.tum");
  const double replay_ate = FrameAte(seq + "/groundtruth.txt", root + "/replay/frames.tum");
  RecordProperty("live_ate_m", std::to_string(live_ate));
  RecordProperty("replay_ate_m", std::to_string(replay_ate));
  EXPECT_LT(live_ate, 0.01);  // the path is about 17 cm
  EXPECT_LE(replay_ate, live_ate * 1.5 + 1e-4)
      << "live " << live_ate << " m, replay " << replay_ate << " m";
}

}  // namespace
}  // namespace dslam::tools
