// dslam-eval: scores an estimated trajectory against ground truth.
//   dslam-eval ate --gt FILE --est FILE [--gt-format tum|kitti|euroc] [--times FILE]
//                  [--align sim3|se3|none] [--plot out.png] [--json]
//   dslam-eval rpe ... [--delta N]
//   dslam-eval scale ... [--segment M]   (estimated / true distance over M-metre segments)
//   dslam-eval perturb --gt FILE [--gt-format ..] [--times FILE] --out FILE [--sigma M]
//                      [--seed N]   (writes ground truth plus Gaussian position noise, TUM)
#include <iostream>
#include <random>
#include <string>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/eval/trajectory_eval.h"
#include "common/eval/trajectory_plot.h"
#include "common/io/trajectory_io.h"

namespace dslam::tools {
namespace {

using common::Status;

constexpr char kUsage[] =
    "Commands:\n"
    "  ate      absolute trajectory error (after alignment)\n"
    "  rpe      relative pose error over --delta frames\n"
    "  scale    where the scale drifts: estimated / true distance over --segment metres\n"
    "  perturb  write ground truth with Gaussian position noise (for testing the evaluator)\n"
    "Run 'dslam-eval COMMAND --help' for the flags.\n";

struct Options {
  std::string gt, est, gt_format = "tum", est_format = "tum", times, align = "sim3", plot, out;
  double max_dt = 0.01;
  double sigma = 0.1;
  double segment_m = 5.0;
  int delta = 1;
  int seed = 1;
  bool json = false;
};

int Fail(const std::string& message) {
  std::cerr << "dslam-eval: " << message << "\n";
  return 1;
}

int RunPerturb(const Options& o) {
  if (o.gt.empty() || o.out.empty()) return Fail("perturb needs --gt and --out");
  auto gt = common::ReadTrajectory(o.gt, o.gt_format, o.times);
  if (!gt.ok()) return Fail(gt.message());
  std::mt19937 rng(static_cast<unsigned>(o.seed));
  std::normal_distribution<double> noise(0.0, o.sigma);
  common::Trajectory out = *gt;
  for (auto& p : out)
    p.world_from_cam.translation += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const Status s = common::WriteTumTrajectory(out, o.out);
  if (!s.ok()) return Fail(s.message());
  std::cout << "wrote " << out.size() << " poses with sigma " << o.sigma << " m per axis to "
            << o.out << "\n";
  return 0;
}

int Run(const std::string& command, const Options& o) {
  if (o.gt.empty() || o.est.empty()) return Fail(command + " needs --gt and --est");
  auto alignment = common::ParseAlignment(o.align);
  if (!alignment.ok()) return Fail(alignment.message());
  auto gt = common::ReadTrajectory(o.gt, o.gt_format, o.times);
  if (!gt.ok()) return Fail(gt.message());
  auto est = common::ReadTrajectory(o.est, o.est_format);
  if (!est.ok()) return Fail(est.message());
  const auto pairs = common::Associate(*gt, *est, o.max_dt);
  if (pairs.empty())
    return Fail("no estimated pose matches a ground-truth time within " + std::to_string(o.max_dt) +
                " s (KITTI ground truth needs --times)");

  if (command == "scale") {
    auto profile = common::ComputeScaleProfile(pairs, o.segment_m, *alignment);
    if (!profile.ok()) return Fail(profile.message());
    if (o.json) {
      std::cout << "{\"segments\": [";
      for (size_t i = 0; i < profile->size(); ++i) {
        const common::ScaleSegment& g = (*profile)[i];
        std::cout << (i ? ", " : "") << "{\"first_s\": " << pairs[g.first].timestamp_s
                  << ", \"last_s\": " << pairs[g.last].timestamp_s << ", \"gt_m\": " << g.gt_length
                  << ", \"ratio\": " << g.ratio << "}";
      }
      std::cout << "]}\n";
    } else {
      std::cout << "scale (" << o.align << " alignment over all " << pairs.size()
                << " poses): estimated / true distance per segment of " << o.segment_m << " m\n";
      for (const common::ScaleSegment& g : *profile)
        std::cout << "  t " << pairs[g.first].timestamp_s << " - " << pairs[g.last].timestamp_s
                  << " s  " << g.gt_length << " m  ratio " << g.ratio << "\n";
    }
    return 0;
  }

  if (command == "rpe") {
    auto rpe = common::ComputeRpe(pairs, o.delta, *alignment);
    if (!rpe.ok()) return Fail(rpe.message());
    if (o.json) {
      std::cout << "{\"translation\": " << common::ToJson(rpe->translation)
                << ", \"rotation_deg\": " << common::ToJson(rpe->rotation_deg) << "}\n";
    } else {
      std::cout << "RPE over " << o.delta << " frames, " << rpe->translation.matched
                << " pairs\n  translation rmse " << rpe->translation.rmse << " m, mean "
                << rpe->translation.mean << " m\n  rotation rmse " << rpe->rotation_deg.rmse
                << " deg, mean " << rpe->rotation_deg.mean << " deg\n";
    }
    return 0;
  }

  auto ate = common::ComputeAte(pairs, *alignment);
  if (!ate.ok()) return Fail(ate.message());
  if (!o.plot.empty()) {
    const Status s = common::PlotTrajectories(
        ate->pairs, "ATE rmse " + std::to_string(ate->stats.rmse) + " m", o.plot);
    if (!s.ok()) return Fail(s.message());
  }
  const auto& s = ate->stats;
  if (o.json) {
    std::string j = common::ToJson(s);
    j.pop_back();
    std::cout << j << ", \"scale\": " << ate->gt_from_est.scale << ", \"estimated\": "
              << est->size() << "}\n";
  } else {
    std::cout << "ATE (" << o.align << " alignment), " << s.matched << " of " << est->size()
              << " poses matched\n  rmse   " << s.rmse << " m\n  mean   " << s.mean
              << " m\n  median " << s.median << " m\n  std    " << s.std << " m\n  min    "
              << s.min << " m\n  max    " << s.max << " m\n  scale  " << ate->gt_from_est.scale
              << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace dslam::tools

int main(int argc, char** argv) {
  using namespace dslam;
  common::InitLogging(argv[0]);
  const std::string command = argc > 1 ? argv[1] : "";
  if (command.empty() || command == "--help" || command == "-h") {
    std::cout << "Usage: dslam-eval COMMAND [flags]\n" << tools::kUsage;
    return command.empty() ? 1 : 0;
  }
  if (command != "ate" && command != "rpe" && command != "scale" && command != "perturb")
    return tools::Fail("unknown command '" + command + "'\n" + tools::kUsage);
  tools::Options o;
  common::FlagParser flags("dslam-eval " + command,
                           "Scores a trajectory against ground truth (positions in metres).");
  flags.Add("gt", &o.gt, "ground-truth trajectory");
  flags.Add("gt-format", &o.gt_format, "tum | kitti | euroc");
  flags.Add("times", &o.times, "times.txt stamping KITTI ground truth");
  if (command == "perturb") {
    flags.Add("out", &o.out, "output TUM file");
    flags.Add("sigma", &o.sigma, "noise per axis, metres");
    flags.Add("seed", &o.seed, "random seed");
  } else {
    flags.Add("est", &o.est, "estimated trajectory (TUM)");
    flags.Add("align", &o.align, "sim3 | se3 | none");
    flags.Add("max-dt", &o.max_dt, "largest time difference for association, s");
    flags.AddSwitch("json", &o.json, "print one JSON object");
    if (command == "ate") flags.Add("plot", &o.plot, "write a top-down plot (PNG)");
    if (command == "rpe") flags.Add("delta", &o.delta, "frame distance");
    if (command == "scale") flags.Add("segment", &o.segment_m, "ground-truth path per segment, metres");
  }
  const auto status = flags.Parse(argc, argv, 2);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!status.ok()) return tools::Fail(status.message());
  return command == "perturb" ? tools::RunPerturb(o) : tools::Run(command, o);
}
