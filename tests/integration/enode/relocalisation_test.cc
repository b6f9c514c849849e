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
#include "support/rendered_sequence.h"
#include "support/output_files.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

const std::string kRoot = std::string(DSLAM_BINARY_DIR) + "/test_out/relocalisation";
constexpr double kClock = 1000.0;  // S01-A-0's first timestamp

// S01-A-0, 32 s at 15 fps (shared with the other tests that replay it).
std::string Rendered() { return testing::RenderedSequence("S01-A-0", 32.0, 15.0); }

// A TUM folder replaying [0, 10) s, `black` black frames, then [24.5, 32) s.
std::string MakeGapSequence(const std::string& name, int black) {
  const std::string src = Rendered();
  const std::string d = kRoot + "/" + name;
  fs::remove_all(d);
  fs::create_directories(d + "/black");
  fs::create_directory_symlink(fs::absolute(src + "/rgb"), d + "/rgb");
  fs::copy_file(src + "/camera.yaml", d + "/camera.yaml");
  fs::copy_file(src + "/groundtruth.txt", d + "/groundtruth.txt");
  cv::imwrite(d + "/black/black.png", cv::Mat::zeros(480, 640, CV_8UC1));
  std::ifstream in(src + "/rgb.txt");
  std::ofstream out(d + "/rgb.txt");
  std::string line;
  bool gap_written = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      out << line << "\n";
      continue;
    }
    const double t = std::stod(line) - kClock;
    if (t >= 10.0 && !gap_written) {
      for (int i = 0; i < black; ++i)
        out << std::fixed << kClock + 10.0 + i / 15.0 << " black/black.png\n";
      gap_written = true;
    }
    if (t < 10.0 || t >= 24.5) out << line << "\n";
  }
  return d;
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
  const Score s = ScoreFrames(seq, o.out);
  EXPECT_GE(s.matched, 150 + kFramesAfterGap - 2);
  EXPECT_LT(s.rmse, 0.005 * s.length) << "ATE " << s.rmse << " m over " << s.length << " m";
}

}  // namespace
}  // namespace dslam::enode
