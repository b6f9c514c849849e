// dslam-eval: scores an estimated trajectory against ground truth.
//   dslam-eval ate --gt FILE --est FILE [--gt-format tum|kitti|euroc] [--times FILE]
//                  [--align sim3|se3|none] [--plot out.png] [--json]
//   dslam-eval rpe ... [--delta N]
//   dslam-eval scale ... [--segment M]   (estimated / true distance over M-metre segments)
//   dslam-eval perturb --gt FILE [--gt-format ..] [--times FILE] --out FILE [--sigma M]
//                      [--seed N]   (writes ground truth plus Gaussian position noise, TUM)
//   dslam-eval edges --map FILE --gt FILE [--gt-format ..] [--times FILE] [--list] [--json]
//                    (whether a saved pose graph's edge information matches the edges' errors)
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <utility>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/eval/edge_consistency.h"
#include "common/eval/trajectory_eval.h"
#include "common/eval/trajectory_plot.h"
#include "common/io/trajectory_io.h"
#include "common/wire/map_file.h"

namespace dslam::tools {
namespace {

using common::Status;

constexpr char kUsage[] =
    "Commands:\n"
    "  ate      absolute trajectory error (after alignment)\n"
    "  rpe      relative pose error over --delta frames\n"
    "  scale    where the scale drifts: estimated / true distance over --segment metres\n"
    "  perturb  write ground truth with Gaussian position noise (for testing the evaluator)\n"
    "  edges    a saved map's (enode --save-map) pose-graph edges against ground truth: the\n"
    "           rotation error of each measurement and its NEES under the edge's information,\n"
    "           per kind (odometry, other); a kind whose information is right has mean 3\n"
    "Run 'dslam-eval COMMAND --help' for the flags.\n";

struct Options {
  std::string map;
  bool list = false;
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

int RunEdges(const Options& o) {
  if (o.map.empty() || o.gt.empty()) return Fail("edges needs --map and --gt");
  auto gt = common::ReadTrajectory(o.gt, o.gt_format, o.times);
  if (!gt.ok()) return Fail(gt.message());
  auto map = common::ReadMapFile(o.map);
  if (!map.ok()) return Fail(map.message());
  std::map<common::KeyframeId, double> times;
  for (const common::Keyframe& kf : map->keyframes) times[kf.id] = kf.timestamp_s;
  auto errors = common::EdgeRotationErrors(map->pose_graph, times, *gt, o.max_dt);
  if (!errors.ok()) return Fail(errors.message() + " (KITTI ground truth needs --times)");
  const std::pair<common::EdgeKind, const char*> kinds[] = {
      {common::EdgeKind::kOdometry, "odometry"}, {common::EdgeKind::kOther, "other"}};
  if (o.json) {
    std::cout << "{";
    bool first = true;
    for (const auto& [kind, name] : kinds) {
      const common::EdgeKindConsistency s = common::Summarise(*errors, kind);
      std::cout << (first ? "" : ", ") << "\"" << name << "\": {\"edges\": " << s.edges
                << ", \"mean_nees\": " << s.mean_nees << ", \"median_nees\": " << s.median_nees
                << ", \"mean_error_deg\": " << s.mean_error_deg
                << ", \"mean_sigma_deg\": " << s.mean_sigma_deg << "}";
      first = false;
    }
    std::cout << "}\n";
    return 0;
  }
  if (o.list)
    for (const common::EdgeRotationError& e : *errors)
      std::cout << "  " << e.from.ToString() << " - " << e.to.ToString() << "  "
                << (e.kind == common::EdgeKind::kOdometry ? "odometry" : "other   ") << "  error "
                << e.error_deg << " deg, sigma " << e.sigma_deg << " deg, NEES " << e.nees << "\n";
  std::cout << "rotation NEES per kind of edge (3 degrees of freedom: mean 3, median 2.37 when "
               "the information is right; larger: over-confident)\n";
  for (const auto& [kind, name] : kinds) {
    const common::EdgeKindConsistency s = common::Summarise(*errors, kind);
    std::cout << "  " << name << ": " << s.edges << " edges";
    if (s.edges > 0)
      std::cout << ", NEES mean " << s.mean_nees << ", median " << s.median_nees << "; error mean "
                << s.mean_error_deg << " deg, claimed sigma mean " << s.mean_sigma_deg << " deg";
    std::cout << "\n";
  }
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
    std::cout << j << ", \"scale\": " << ate->gt_from_est.scale
              << ", \"estimated\": " << est->size() << "}\n";
  } else {
    std::cout << "ATE (" << o.align << " alignment), " << s.matched << " of " << est->size()
              << " poses matched\n  rmse   " << s.rmse << " m\n  mean   " << s.mean
              << " m\n  median " << s.median << " m\n  std    " << s.std << " m\n  min    " << s.min
              << " m\n  max    " << s.max << " m\n  scale  " << ate->gt_from_est.scale << "\n";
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
  if (command != "ate" && command != "rpe" && command != "scale" && command != "perturb" &&
      command != "edges")
    return tools::Fail("unknown command '" + command + "'\n" + tools::kUsage);
  tools::Options o;
  common::FlagParser flags("dslam-eval " + command,
                           "Scores a trajectory against ground truth (positions in metres).");
  flags.Add("gt", &o.gt, "ground-truth trajectory");
  flags.Add("gt-format", &o.gt_format, "tum | kitti | euroc");
  flags.Add("times", &o.times, "times.txt stamping KITTI ground truth");
  if (command == "edges") {
    flags.Add("map", &o.map, "map file saved by enode --save-map");
    flags.Add("max-dt", &o.max_dt,
              "largest time difference between a keyframe and its ground truth, s");
    flags.AddSwitch("list", &o.list, "print every edge");
    flags.AddSwitch("json", &o.json, "print one JSON object");
  } else if (command == "perturb") {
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
    if (command == "scale")
      flags.Add("segment", &o.segment_m, "ground-truth path per segment, metres");
  }
  const auto status = flags.Parse(argc, argv, 2);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!status.ok()) return tools::Fail(status.message());
  if (command == "edges") return tools::RunEdges(o);
  return command == "perturb" ? tools::RunPerturb(o) : tools::Run(command, o);
}
