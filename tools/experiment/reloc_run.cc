#include "experiment/reloc_run.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/collab_run.h"
#include "experiment/process.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

using common::Result;
using common::Status;

constexpr double kFps = 15.0;
constexpr double kSeconds = 32.0;

// A TUM folder replaying [0, cut_from) s of `src`, `black` black frames from cut_from on,
// then [resume_at, end) s (images linked, ground truth and calibration copied).
Status MakeGapSequence(const std::string& src, const std::string& dst, const RelocScenario& s) {
  std::error_code ec;
  fs::remove_all(dst, ec);
  fs::create_directories(dst + "/black");
  fs::create_directory_symlink(fs::absolute(src + "/rgb"), dst + "/rgb", ec);
  if (ec) return Status::Error("cannot link " + src + "/rgb: " + ec.message());
  fs::copy_file(src + "/camera.yaml", dst + "/camera.yaml", ec);
  fs::copy_file(src + "/groundtruth.txt", dst + "/groundtruth.txt", ec);
  if (ec) return Status::Error("cannot copy " + src + "'s calibration and ground truth");
  const cv::Mat first = cv::imread(src + "/rgb/000000.png", cv::IMREAD_GRAYSCALE);
  if (first.empty()) return Status::Error(src + "/rgb/000000.png is missing");
  if (!cv::imwrite(dst + "/black/black.png", cv::Mat::zeros(first.size(), CV_8UC1)))
    return Status::Error("cannot write " + dst + "/black/black.png");
  std::ifstream in(src + "/rgb.txt");
  std::ofstream out(dst + "/rgb.txt");
  std::string line;
  bool have_clock = false, gap_written = false;
  double clock = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      out << line << "\n";
      continue;
    }
    if (!have_clock) clock = std::stod(line), have_clock = true;
    const double t = std::stod(line) - clock;
    if (t >= s.cut_from_s && !gap_written) {
      for (int i = 0; i < s.black_frames; ++i)
        out << std::fixed << std::setprecision(6) << clock + s.cut_from_s + i / kFps << " black/black.png\n";
      gap_written = true;
    }
    if (t < s.cut_from_s || t >= s.resume_at_s) out << line << "\n";
  }
  return out ? Status::Ok() : Status::Error("cannot write " + dst + "/rgb.txt");
}

int StatsInt(const std::string& stats, const std::string& key) {
  std::ifstream in(stats);
  std::stringstream text;
  text << in.rdbuf();
  return static_cast<int>(JsonNumber(text.str(), key).value_or(-1));
}

}  // namespace

std::vector<RelocScenario> DefaultRelocScenarios() {
  // 15 fps: [0, 10) s = 150 frames, [24.5, 32) s = 113; [0, 8) = 120, [11, 32) = 315.
  return {{"jump", 10.0, 0, 24.5, 150 + 113},
          {"covered lens, then jump", 10.0, 10, 24.5, 150 + 113},
          {"covered lens 3 s (sub-map)", 8.0, 45, 11.0, 120 + 315}};
}

Result<std::vector<RelocOutcome>> RunRelocalisation(const RelocRunOptions& o) {
  fs::create_directories(o.out_dir);
  const std::string rendered = o.out_dir + "/S01-A-0-seed" + std::to_string(o.seed) + "-32s-15fps";
  if (!fs::exists(rendered + "/groundtruth.txt")) {
    auto pid = Spawn({o.bin_dir + "/dslam-render", "--sequence", "S01-A-0", "--out", rendered, "--seed",
                      std::to_string(o.seed), "--seconds", std::to_string(kSeconds), "--fps",
                      std::to_string(kFps), "--quiet"},
                     rendered + ".log");
    if (!pid.ok()) return pid.status();
    if (WaitFor(*pid) != 0) return Status::Error("rendering failed (" + rendered + ".log)");
  }
  std::vector<RelocOutcome> outcomes;
  for (size_t i = 0; i < o.scenarios.size(); ++i) {
    const RelocScenario& s = o.scenarios[i];
    const std::string seq = o.out_dir + "/sequence" + std::to_string(i);
    const std::string out = o.out_dir + "/run" + std::to_string(i);
    DSLAM_RETURN_IF_ERROR(MakeGapSequence(rendered, seq, s));
    std::vector<std::string> argv = {o.bin_dir + "/enode", "--dataset", seq, "--format", "tum", "--calib",
                                     seq + "/camera.yaml", "--out", out, "--node-id", "1"};
    argv.insert(argv.end(), o.enode_args.begin(), o.enode_args.end());
    fs::create_directories(out);
    auto pid = Spawn(argv, out + ".log");
    if (!pid.ok()) return pid.status();
    RelocOutcome r;
    r.scenario = s;
    r.exit_code = WaitFor(*pid);
    const std::string stats = out + "/stats.json";
    r.relocalisations = StatsInt(stats, "relocalisations");
    r.submaps = StatsInt(stats, "submaps");
    r.submap_joins = StatsInt(stats, "submap_joins");
    r.tracking_lost = StatsInt(stats, "tracking_lost");
    auto gt = common::ReadTumTrajectory(seq + "/groundtruth.txt");
    auto est = common::ReadTumTrajectory(out + "/frames.tum");
    if (gt.ok() && est.ok()) {
      const auto pairs = common::Associate(*gt, *est, 1e-3);
      r.matched_frames = static_cast<int>(pairs.size());
      for (size_t k = 1; k < pairs.size(); ++k)
        r.path_m += (pairs[k].gt.translation - pairs[k - 1].gt.translation).norm();
      auto ate = common::ComputeAte(pairs, common::Alignment::kSim3);
      if (ate.ok()) r.ate_m = ate->stats.rmse;
    }
    const bool submap = s.black_frames / kFps > 2.0;
    const int spare = submap ? 10 : 2;
    const bool resolved = submap ? r.submaps >= 1 && r.submap_joins >= 1 : r.relocalisations >= 1;
    r.ok = r.exit_code == 0 && resolved && r.matched_frames >= s.expected_frames - spare && r.ate_m >= 0 &&
           r.ate_m < 0.005 * r.path_m;
    outcomes.push_back(r);
  }
  return outcomes;
}

std::string FormatRelocalisation(const std::vector<RelocOutcome>& outcomes) {
  std::ostringstream s;
  s << "| scenario | relocalisations | sub-maps / joined | frames tracked / expected | frames ATE | "
       "bar met |\n|---|---|---|---|---|---|\n";
  for (const RelocOutcome& r : outcomes) {
    s << "| " << r.scenario.name << " | " << r.relocalisations << " | " << r.submaps << " / "
      << r.submap_joins << " | " << r.matched_frames << " / " << r.scenario.expected_frames << " | ";
    if (r.ate_m >= 0 && r.path_m > 0)
      s << std::fixed << std::setprecision(2) << 100.0 * r.ate_m / r.path_m << " % of " << r.path_m << " m";
    else
      s << "-";
    s << " | " << (r.ok ? "yes" : "no") << (r.exit_code != 0 ? " (exit " + std::to_string(r.exit_code) + ")" : "")
      << " |\n";
    s.unsetf(std::ios::fixed);
  }
  return s.str();
}

}  // namespace dslam::tools
