// dslam-experiment: the seed's experiments on the rendered dataset.
//   dslam-experiment merge [--trials 100] [--pair S01-A-P20,S01-B-0] [--out DIR]
//       Experiment I: merge success rate and the merged relative transform's error.
//   dslam-experiment ate [--runs 5] [--pairs A,B;C,D] [--out DIR]
//       Experiment II: each node's merged keyframe trajectory against ground truth.
//   dslam-experiment real --dataset DIR --format kitti|tum|euroc --calib FILE --segments 0-59,40-99
//   dslam-experiment real --agent DIR[:format[:groundtruth]] --agent ... [--runs N] [--realtime]
//       Experiment III: the same on recorded sequences, scored against their ground truth
//       (real_run.h, docs/merge.md).
//   dslam-experiment recall [--pairs 600] [--disjoint 1000] [--out DIR]
//       Recall of the mnode's overlap test over viewpoint angle, roll and distance ratio,
//       and false positives on disjoint pairs (recall_benchmark.h, docs/backend.md);
//       with --sequences A,B: keyframe pairs along two rendered sequences instead.
//   dslam-experiment features --keyframes DIR[,DIR] [--repeats 3] [--out DIR]
//       Detection + description time per keyframe, SIFT and ORB alternating, and the
//       keyframe's bytes on the wire per feature setting (descriptor_cost.h).
//   dslam-experiment reloc [--enode-args "--descriptor orb"] [--out DIR]
//       Relocalisation after a jump and a covered lens (reloc_run.h).
// docs/descriptors.md uses all of them (scripts/descriptor-report.sh).
// Each trial renders its own scene (--seed base + trial), so trials differ by scene.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/eval/merge_eval.h"
#include "common/eval/trajectory_eval.h"
#include "common/eval/trajectory_plot.h"
#include "enode/ar/ar_script.h"
#include "experiment/ar_score.h"
#include "experiment/collab_run.h"
#include "experiment/descriptor_cost.h"
#include "experiment/process.h"
#include "experiment/real_run.h"
#include "experiment/reloc_run.h"
#include "experiment/recall_benchmark.h"
#include "experiment/report_plot.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

struct Options {
  std::string out = "out/experiment";
  std::string bin;
  std::string pair = "S01-A-P20,S01-B-0";
  std::string pairs = "S01-A-0,S01-B-0;S01-A-P20,S01-B-0;S01-A-0,S01-B-N20;S01-A-P20,S01-B-N20";
  int trials = 100;
  int runs = 5;
  int seed = 1;
  double seconds = 10.0;
  double ok_translation_m = 0.05;
  double ok_rotation_deg = 5.0;
  std::string ar_script_dir;
  std::string enode_args, mnode_args;  // extra flags for every enode / the mnode
  bool resume = false;                 // merge: reuse the trials already in merge_trials.csv
  // real: the agents, as segments of one sequence or as sequences of their own
  std::string dataset, format, calib, groundtruth, segments;
  std::vector<std::string> agents;
  bool realtime = false;
};

std::vector<std::string> SplitWords(const std::string& s) {
  std::vector<std::string> words;
  std::istringstream in(s);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

std::pair<std::string, std::string> SplitPair(const std::string& s) {
  const auto comma = s.find(',');
  return {s.substr(0, comma), comma == std::string::npos ? "" : s.substr(comma + 1)};
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

CollabRunOptions RunOptions(const Options& o, const std::string& a, const std::string& b, int seed,
                            const std::string& dir) {
  CollabRunOptions r;
  r.bin_dir = o.bin;
  r.data_dir = o.out + "/data";
  r.out_dir = dir;
  r.sequence_a = a;
  r.sequence_b = b;
  r.seed = seed;
  r.seconds = o.seconds;
  r.enode_extra_args = SplitWords(o.enode_args);
  r.mnode_extra_args = SplitWords(o.mnode_args);
  return r;
}

int RunMergeExperiment(const Options& o) {
  const auto [seq_a, seq_b] = SplitPair(o.pair);
  std::vector<double> trans, rot, scale;
  // At the end of the run (RunScore::final_*), for the trials where it could be scored.
  std::vector<double> end_trans, end_rot;
  int merged = 0, ok = 0;
  std::vector<TrialErrors> plotted;
  fs::create_directories(o.out);
  // --resume: the trials an earlier, stopped run of this experiment already wrote.
  std::map<int, std::vector<std::string>> done;
  if (o.resume) {
    std::ifstream old(o.out + "/merge_trials.csv");
    std::string line;
    std::getline(old, line);  // header
    while (std::getline(old, line)) {
      std::vector<std::string> f;
      std::stringstream fields(line);
      for (std::string v; std::getline(fields, v, ',');) f.push_back(v);
      while (f.size() < 8) f.emplace_back();
      if (!f[0].empty()) done[std::atoi(f[0].c_str())] = f;
    }
    std::fprintf(stderr, "resuming: %zu trials already in %s/merge_trials.csv\n", done.size(), o.out.c_str());
  }
  std::ofstream csv(o.out + "/merge_trials.csv");
  csv << "trial,seed,merged,translation_m,rotation_deg,scale_error,final_translation_m,final_rotation_deg\n";
  for (int trial = 0; trial < o.trials; ++trial) {
    const int seed = o.seed + trial;
    if (auto it = done.find(trial); it != done.end() && std::atoi(it->second[1].c_str()) == seed) {
      const auto& f = it->second;
      const bool was_merged = f[2] == "1", was_scored = was_merged && !f[3].empty();
      merged += was_merged;
      if (was_scored) {
        trans.push_back(std::atof(f[3].c_str()));
        rot.push_back(std::atof(f[4].c_str()));
        scale.push_back(std::atof(f[5].c_str()));
        ok += trans.back() <= o.ok_translation_m && rot.back() <= o.ok_rotation_deg;
      }
      if (!f[6].empty()) {
        end_trans.push_back(std::atof(f[6].c_str()));
        end_rot.push_back(std::atof(f[7].c_str()));
      }
      csv << f[0] << "," << f[1] << "," << f[2] << "," << f[3] << "," << f[4] << "," << f[5] << ","
          << f[6] << "," << f[7] << "\n";
      plotted.push_back({trial, was_merged, was_scored ? trans.back() * 100 : 0, was_scored ? rot.back() : 0,
                         was_scored});
      continue;
    }
    const std::string dir = o.out + "/merge/trial" + std::to_string(trial);
    auto run = RunCollaborative(RunOptions(o, seq_a, seq_b, seed, dir));
    if (!run.ok()) {
      std::cerr << "trial " << trial << ": " << run.message() << "\n";
      return 1;
    }
    bool scored = false;
    auto score = ScoreRun(*run);
    if (!score.ok()) std::cerr << "trial " << trial << ": " << score.message() << "\n";
    if (run->merge) ++merged;
    if (score.ok() && score->merged) {
      scored = true;
      trans.push_back(score->translation_m);
      rot.push_back(score->rotation_deg);
      scale.push_back(score->scale_error);
      ok += score->translation_m <= o.ok_translation_m && score->rotation_deg <= o.ok_rotation_deg;
      csv << trial << "," << seed << ",1," << score->translation_m << "," << score->rotation_deg << ","
          << score->scale_error << ",";
      if (score->final_scored) {
        end_trans.push_back(score->final_translation_m);
        end_rot.push_back(score->final_rotation_deg);
        csv << score->final_translation_m << "," << score->final_rotation_deg;
      } else {
        csv << ",";
      }
      csv << "\n";
    }
    if (!scored) csv << trial << "," << seed << "," << (run->merge ? 1 : 0) << ",,,,,\n";
    csv.flush();  // a long experiment that is stopped keeps what it measured
    plotted.push_back({trial, run->merge.has_value(), scored ? trans.back() * 100 : 0,
                       scored ? rot.back() : 0, scored});
    std::fprintf(stderr, "trial %d/%d: %s%s%s\n", trial + 1, o.trials, run->merge ? "merged" : "no merge",
                 scored ? (", error " + std::to_string(trans.back() * 100) + " cm, " +
                           std::to_string(rot.back()) + " deg").c_str()
                        : "",
                 scored && score->final_scored
                     ? (" (end of the run " + std::to_string(score->final_translation_m * 100) + " cm, " +
                        std::to_string(score->final_rotation_deg) + " deg)").c_str()
                     : "");
  }
  auto mean_std = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x;
    if (!v.empty()) m /= static_cast<double>(v.size());
    for (double x : v) s += (x - m) * (x - m);
    if (v.size() > 1) s = std::sqrt(s / static_cast<double>(v.size() - 1));
    return std::pair<double, double>(m, s);
  };
  const auto [tm, ts] = mean_std(trans);
  const auto [rm, rs] = mean_std(rot);
  int within_bar = 0;
  double worst_t = 0, worst_r = 0;
  for (size_t i = 0; i < trans.size(); ++i) {
    within_bar += trans[i] <= 0.015 && rot[i] <= 1.5;
    worst_t = std::max(worst_t, trans[i]);
    worst_r = std::max(worst_r, rot[i]);
  }
  int end_ok = 0, end_within = 0;
  for (size_t i = 0; i < end_trans.size(); ++i) {
    end_ok += end_trans[i] <= o.ok_translation_m && end_rot[i] <= o.ok_rotation_deg;
    end_within += end_trans[i] <= 0.015 && end_rot[i] <= 1.5;
  }
  const auto [etm, ets] = mean_std(end_trans);
  const auto [erm, ers] = mean_std(end_rot);
  std::ostringstream report;
  report << "# Experiment I: merge of " << seq_a << " and " << seq_b << "\n\n"
         << "| trials | merges | correct merges (<= " << o.ok_translation_m * 100 << " cm, <= "
         << o.ok_rotation_deg << " deg) | within 1.5 cm and 1.5 deg | translation error (cm) | rotation error (deg) | worst (cm / deg) |\n"
         << "|---|---|---|---|---|---|---|\n"
         << "| " << o.trials << " | " << merged << " | " << ok << " | " << within_bar << " | " << tm * 100
         << " +- " << ts * 100 << " | " << rm << " +- " << rs << " | " << worst_t * 100 << " / " << worst_r
         << " |\n\n"
         << "At the end of the run (the merge as each node's joined map holds it, the worse node; "
         << end_trans.size() << " trials scored):\n\n"
         << "| correct (<= " << o.ok_translation_m * 100 << " cm, <= " << o.ok_rotation_deg
         << " deg) | within 1.5 cm and 1.5 deg | translation error (cm) | rotation error (deg) |\n"
         << "|---|---|---|---|\n"
         << "| " << end_ok << " | " << end_within << " | " << etm * 100 << " +- " << ets * 100 << " | " << erm
         << " +- " << ers << " |\n\n"
         << "Errors are mean +- standard deviation over the merged trials.\n"
         << "Per trial: merge_trials.csv and experiment1.png (lines at 1.5 cm and 1.5 deg). "
            "Seed's figures: 96/100, 2.7 cm, 5.3 deg.\n";
  const auto plot = PlotTrialErrors(plotted, 1.5, 1.5,
                                    "Experiment I: " + seq_a + " + " + seq_b + ", " +
                                        std::to_string(merged) + "/" + std::to_string(o.trials) + " merged",
                                    o.out + "/experiment1.png");
  if (!plot.ok()) std::cerr << plot.message() << "\n";
  std::ofstream(o.out + "/experiment1.md") << report.str();
  std::cout << report.str();
  return 0;
}

// The merge in pictures: each node's map snapshots around the merge, and dslam-inspect's
// images of the keyframe pair behind it.
void ShowMergePictures(const Options& o, const CollabRunResult& run) {
  std::printf("map snapshots (own map blue, the peer's orange; from above and in perspective):\n");
  for (const std::string& out : {run.out_a, run.out_b})
    for (const char* name : {"merge1_before", "merge1_after", "final"})
      for (const char* view : {"_top.png", "_perspective.png"}) {
        const std::string path = out + "/snapshots/" + name + view;
        if (fs::exists(path)) std::printf("  %s\n", path.c_str());
      }
  const std::string inspect_dir = o.out + "/inspect";
  auto pid = Spawn({o.bin + "/dslam-inspect", "--merge", o.out + "/mnode/events.jsonl", "--keyframes",
                    run.out_a + "/keyframes-dkf," + run.out_b + "/keyframes-dkf", "--out", inspect_dir},
                   o.out + "/inspect.log");
  if (!pid.ok() || WaitFor(*pid) != 0) {
    std::printf("dslam-inspect found no picture of the merge pair (see %s/inspect.log)\n", o.out.c_str());
  } else {
    std::printf("the keyframe pair behind the merge (dslam-inspect, %s/inspect.log):\n", o.out.c_str());
    for (const auto& e : fs::directory_iterator(inspect_dir))
      std::printf("  %s\n", e.path().string().c_str());
  }
  std::printf(
      "with `enode --viewer` a 3D window shows this map live: the semi-dense points and keyframe\n"
      "frustums of the node's own map in blue, each merged peer's in its own colour (orange, green,\n"
      "...), the current camera in white; mouse to orbit/zoom, g toggles the pose-graph edges\n"
      "(docs/viewer.md)\n");
}

// Where each node draws the other's cube, against ground truth (the scripts' first place).
void ShowArAccuracy(const Options& o, const CollabRunResult& run) {
  for (int placer = 1; placer <= 2; ++placer) {
    const std::string script = o.ar_script_dir + "/node" + std::to_string(placer) + ".ar";
    auto commands = enode::ReadArScript(script);
    if (!commands.ok() || commands->empty()) continue;
    ArPlacement p;
    p.own_keyframes = (placer == 1 ? run.out_a : run.out_b) + "/own_keyframes.tum";
    p.groundtruth = placer == 1 ? run.gt_a : run.gt_b;
    p.owner = static_cast<uint32_t>(placer);
    p.time_s = commands->front().time_s;
    p.u = commands->front().u;
    p.v = commands->front().v;
    // The peer's view measures the merge; the placer's own view, the placement and its tracking.
    for (int viewer : {3 - placer, placer}) {
      const std::string viewer_out = viewer == 1 ? run.out_a : run.out_b;
      auto s = ScoreArObject(p, viewer_out + "/ar/objects.csv", viewer == 1 ? run.gt_a : run.gt_b, o.seed);
      if (!s.ok()) {
        std::printf("AR: node %d's cube in node %d's view: %s\n", placer, viewer, s.message().c_str());
        continue;
      }
      std::printf("AR: node %d's cube drawn by node %d%s in %d frames, %.2f px from where ground truth "
                  "puts it (median; 90%%: %.2f px, max %.2f px)\n",
                  placer, viewer, viewer == placer ? " (its own)" : "", s->frames, s->median_px, s->p90_px,
                  s->max_px);
    }
  }
}

// Time (since the mnode started) of the first overlap between two nodes in an event log.
std::optional<double> FirstOverlapTime(const std::string& events) {
  std::ifstream in(events);
  std::string line;
  while (std::getline(in, line))
    if (line.find("\"event\": \"overlap\"") != std::string::npos) return JsonNumber(line, "t");
  return std::nullopt;
}

// The mnode's web view as it was when the run ended (the mnode's DIR/view.html), as a
// picture when chromium is installed.
void ShowWebView(const Options& o) {
  const std::string page = fs::absolute(o.out + "/mnode/view.html").string();
  if (!fs::exists(page)) return;
  const std::string png = o.out + "/mnode/view.png";
  std::string chromium;
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (access(candidate, X_OK) == 0) chromium = candidate;
  if (!chromium.empty()) {
    auto pid = Spawn({chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
                      "--user-data-dir=" + fs::absolute(o.out + "/mnode/chromium-profile").string(),
                      "--window-size=1400,1000", "--virtual-time-budget=2000", "--screenshot=" + fs::absolute(png).string(),
                      "file://" + page},
                     o.out + "/mnode/chromium.log");
    if (pid.ok() && WaitFor(*pid) == 0 && fs::exists(png)) {
      fs::remove_all(o.out + "/mnode/chromium-profile");
      std::printf("the mnode's web view at the end: %s (page: %s)\n", png.c_str(), page.c_str());
      return;
    }
  }
  std::printf("the mnode's web view at the end: %s (no chromium for a screenshot)\n", page.c_str());
}

// The main job: one collaborative run, explained as it goes.
int RunDemo(const Options& o) {
  const auto [a, b] = SplitPair(o.pair);
  CollabRunOptions r = RunOptions(o, a, b, o.seed, o.out);
  r.enode_extra_args.push_back("--ar");
  r.per_node_args.resize(2);
  for (int n = 1; n <= 2; ++n) {
    std::vector<std::string>& args = r.per_node_args[n - 1];
    const std::string node_out = o.out + "/enode" + std::to_string(n);
    if (!o.ar_script_dir.empty())
      args.insert(args.end(), {"--ar-script", o.ar_script_dir + "/node" + std::to_string(n) + ".ar"});
    // Pictures of the maps (before/after the merge) and the keyframes for dslam-inspect.
    args.insert(args.end(), {"--map-snapshots", node_out + "/snapshots", "--dump-keyframes",
                             node_out + "/keyframes-dkf"});
  }
  // The mnode's live web view (mnode --http; docs/viewer.md).
  const std::string web = "127.0.0.1:" + std::to_string(FreePort());
  r.mnode_extra_args.insert(r.mnode_extra_args.end(), {"--http", web});
  std::cout << "rendering " << a << " and " << b << " (" << o.seconds << " s each), then mnode + 2 enodes on 127.0.0.1 ..." << std::endl;
  std::cout << "watch it live: http://" << web << "/ (the mnode's web view, while the run lasts)" << std::endl;
  auto run = RunCollaborative(r);
  if (!run.ok()) {
    std::cerr << "dslam-experiment: " << run.message() << "\n";
    return 1;
  }
  std::cout << "exit codes: mnode " << run->exit_mnode << ", enode 1 " << run->exit_a << ", enode 2 " << run->exit_b << "\n";
  auto score = ScoreRun(*run);
  if (!score.ok()) {
    std::cerr << "dslam-experiment: " << score.message() << "\n";
    return 1;
  }
  if (score->merged) {
    std::printf("merge: nodes %u and %u merged %.2f s after the mnode started\n", run->merge->node_a,
                run->merge->node_b, score->merge_time_s);
    if (const auto first = FirstOverlapTime(run->events))
      std::printf("first overlap between the nodes %.2f s after the mnode started, merge command %.2f s "
                  "later\n", *first, score->merge_time_s - *first);
    std::printf("merged maps' relative transform error: %.2f cm, %.3f deg, scale %.4f\n",
                100 * score->translation_m, score->rotation_deg, score->scale_error);
    if (score->final_scored)
      std::printf("the same at the end of the run, as the joined maps hold it after the edges found "
                  "since: %.2f cm, %.3f deg\n",
                  100 * score->final_translation_m, score->final_rotation_deg);
  } else {
    std::printf("no merge happened (see %s/mnode/events.jsonl)\n", o.out.c_str());
  }
  std::printf("enode 1 (%s): own keyframes ATE %.4f m, merged keyframes ATE %.4f m\n", a.c_str(),
              score->own_ate_a, score->merged_ate_a);
  std::printf("enode 2 (%s): own keyframes ATE %.4f m, merged keyframes ATE %.4f m\n", b.c_str(),
              score->own_ate_b, score->merged_ate_b);
  for (const std::string& out : {run->out_a, run->out_b}) {
    auto gt = common::ReadTumTrajectory(out == run->out_a ? run->gt_a : run->gt_b);
    auto est = common::ReadTumTrajectory(out + "/frames.tum");
    if (!gt.ok() || !est.ok()) continue;
    auto ate = common::ComputeAte(common::Associate(*gt, *est, 0.01), common::Alignment::kSim3);
    if (ate.ok()) (void)common::PlotTrajectories(ate->pairs, "frames ATE " + std::to_string(ate->stats.rmse) + " m", out + "/trajectory.png");
  }
  if (score->merged) ShowMergePictures(o, *run);
  if (score->merged && !o.ar_script_dir.empty()) ShowArAccuracy(o, *run);
  ShowWebView(o);
  std::printf("outputs: %s (AR frames in enode1/ar and enode2/ar, plots enode*/trajectory.png)\n", o.out.c_str());
  return run->exit_a == 0 && run->exit_b == 0 && score->merged ? 0 : 1;
}

// The node's keyframes.tum (own and peers' keyframes) against the ground truth of both
// sequences, Sim(3)-aligned, as a top-down plot.
common::Status PlotMergedKeyframes(const CollabRunResult& run, const std::string& node_out,
                                   const std::string& title, const std::string& png) {
  auto combined = CombinedGroundTruth(run);
  if (!combined.ok()) return combined.status();
  auto est = common::ReadTumTrajectory(node_out + "/keyframes.tum");
  if (!est.ok()) return est.status();
  auto ate = common::ComputeAte(common::Associate(*combined, *est, 0.01), common::Alignment::kSim3);
  if (!ate.ok()) return ate.status();
  return common::PlotTrajectories(ate->pairs, title, png);
}

int RunAteExperiment(const Options& o) {
  std::ostringstream table;
  table << "# Experiment II: merged keyframe trajectories against ground truth\n\n"
        << "Median of " << o.runs << " runs (scene seeds " << o.seed << ".." << o.seed + o.runs - 1
        << "), Sim(3)-aligned ATE RMSE of each node's merged keyframes.tum.\n\n"
        << "| pair | node 1 ATE (m) | node 1 % | node 2 ATE (m) | node 2 % | merges |\n|---|---|---|---|---|---|\n";
  std::stringstream pairs(o.pairs);
  std::string pair;
  std::vector<std::string> figures;
  while (std::getline(pairs, pair, ';')) {
    const auto [a, b] = SplitPair(pair);
    std::vector<double> ate[2], pct[2];
    int merges = 0;
    for (int run = 0; run < o.runs; ++run) {
      const std::string dir = o.out + "/ate/" + a + "_" + b + "/run" + std::to_string(run);
      auto r = RunCollaborative(RunOptions(o, a, b, o.seed + run, dir));
      if (!r.ok()) {
        std::cerr << r.message() << "\n";
        return 1;
      }
      merges += r->merge.has_value();
      auto score = ScoreRun(*r);
      if (!score.ok()) {
        std::cerr << score.message() << "\n";
        return 1;
      }
      for (int k = 0; k < 2; ++k) {
        const double rmse = k == 0 ? score->merged_ate_a : score->merged_ate_b;
        if (rmse < 0) continue;
        ate[k].push_back(rmse);
        pct[k].push_back(100 * rmse / score->combined_length_m);
        // Each node's merged keyframes against both ground truths (the seed's Figure 10).
        const std::string png = dir + "/enode" + std::to_string(k + 1) + "_merged.png";
        const auto plotted = PlotMergedKeyframes(*r, k == 0 ? r->out_a : r->out_b,
                                                 a + " + " + b + ", node " + std::to_string(k + 1) +
                                                     " merged keyframes, ATE " + std::to_string(pct[k].back()) + " %",
                                                 png);
        if (!plotted.ok()) {
          std::cerr << plotted.message() << "\n";
        } else if (run == 0) {
          const std::string name = a + "_" + b + "_enode" + std::to_string(k + 1) + ".png";
          std::error_code ec;
          fs::copy_file(png, o.out + "/" + name, fs::copy_options::overwrite_existing, ec);
          figures.push_back(name);
        }
      }
      std::fprintf(stderr, "%s + %s run %d/%d done\n", a.c_str(), b.c_str(), run + 1, o.runs);
    }
    table << "| " << a << " + " << b << " | " << Median(ate[0]) << " | " << Median(pct[0]) << " | "
          << Median(ate[1]) << " | " << Median(pct[1]) << " | " << merges << "/" << o.runs << " |\n";
  }
  table << "\nPercentages are of the combined ground-truth length of both sequences.\n";
  if (!figures.empty()) {
    table << "\nThe first run of each pair, every node's merged keyframes (grey: ground truth, "
             "blue: estimate after Sim(3) alignment, red: errors):\n\n";
    for (const auto& f : figures) table << "![" << f << "](" << f << ")\n";
  }
  std::ofstream(o.out + "/experiment2.md") << table.str();
  std::cout << table.str();
  return 0;
}

// The overlap recall benchmark: recall.md (tables), recall_pairs.csv (every pair),
// recall.png (recall grid and roll bars).
int RunRecallExperiment(const std::string& out, const RecallBenchmarkOptions& options) {
  auto result = RunRecallBenchmark(options);
  if (!result.ok()) {
    std::cerr << "dslam-experiment recall: " << result.message() << "\n";
    return 1;
  }
  std::ofstream csv(out + "/recall_pairs.csv");
  csv << "kind,view_a,view_b,angle_deg,roll_deg,distance_ratio,shared_ab,shared_ba,detected,matches,"
         "inliers,rotation_error_deg,point_error_rel\n";
  for (const RecallPair& p : result->pairs)
    csv << PairKindName(p.kind) << "," << p.view_a << "," << p.view_b << "," << p.angle_deg << ","
        << p.roll_deg << "," << p.distance_ratio << "," << p.shared_ab << "," << p.shared_ba << ","
        << p.detected << "," << p.matches << "," << p.inliers << "," << p.rotation_error_deg << ","
        << p.translation_error_rel << "\n";
  const std::string report = FormatRecallReport(*result, options);
  std::ofstream(out + "/recall.md") << report;
  std::cout << report;

  const RecallTable t = TabulateRecall(*result, options.min_shared);
  RecallFigure f;
  f.title = "mnode overlap recall, pairs sharing >= " + std::to_string(static_cast<int>(100 * options.min_shared)) +
            " %; false positives " +
            std::to_string(t.disjoint_other_scene.detected + t.disjoint_same_scene.detected) + " of " +
            std::to_string(t.disjoint_other_scene.pairs + t.disjoint_same_scene.pairs) + " disjoint pairs";
  auto label = [](const std::vector<double>& e, size_t i, const char* unit) {
    std::ostringstream s;
    s.precision(3);
    s << e[i] << "-" << e[i + 1] << unit;
    return s.str();
  };
  for (size_t a = 0; a + 1 < kRecallAngleEdgesDeg.size(); ++a) {
    f.row_labels.push_back(label(kRecallAngleEdgesDeg, a, " deg"));
    f.detected.emplace_back();
    f.pairs.emplace_back();
    for (const RecallCount& c : t.angle_ratio[a]) {
      f.detected.back().push_back(c.detected);
      f.pairs.back().push_back(c.pairs);
    }
  }
  for (size_t r = 0; r + 1 < kRecallRatioEdges.size(); ++r)
    f.column_labels.push_back("ratio " + label(kRecallRatioEdges, r, ""));
  for (size_t r = 0; r + 1 < kRecallRollEdgesDeg.size(); ++r) {
    f.roll_labels.push_back(label(kRecallRollEdgesDeg, r, " deg"));
    int detected = 0, pairs = 0;
    for (const RecallCount& c : t.roll_angle[r]) {
      detected += c.detected;
      pairs += c.pairs;
    }
    f.roll_detected.push_back(detected);
    f.roll_pairs.push_back(pairs);
  }
  if (auto s = PlotRecall(f, out + "/recall.png"); !s.ok()) std::cerr << s.message() << "\n";
  std::cout << "outputs: " << out << "/recall.md, recall_pairs.csv, recall.png\n";
  return 0;
}

// Keyframe pairs along two rendered sequences: sequence_pairs.md and .csv.
int RunSequencePairExperiment(const std::string& out, const SequencePairOptions& pairs,
                              const RecallBenchmarkOptions& options) {
  auto rows = RunSequencePairs(pairs, options);
  if (!rows.ok()) {
    std::cerr << "dslam-experiment recall: " << rows.message() << "\n";
    return 1;
  }
  std::ofstream csv(out + "/sequence_pairs.csv");
  csv << "t_a,t_b,shared_ab,shared_ba,features_a,features_b,ratio_matches,true_matches,detected,inliers,"
         "rotation_error_deg,point_error_rel\n";
  for (const SequencePairRow& r : *rows)
    csv << r.t_a << "," << r.t_b << "," << r.decision.shared_ab << "," << r.decision.shared_ba << ","
        << r.features_a << "," << r.features_b << "," << r.ratio_matches << "," << r.true_matches << ","
        << r.decision.detected << "," << r.decision.inliers << "," << r.decision.rotation_error_deg << ","
        << r.decision.translation_error_rel << "\n";
  const std::string report = FormatSequencePairs(*rows, pairs, options);
  std::ofstream(out + "/sequence_pairs.md") << report;
  std::cout << report << "outputs: " << out << "/sequence_pairs.md, sequence_pairs.csv\n";
  return 0;
}

// Detection + description times and wire sizes (features.md).
int RunFeatureCost(const std::string& out, const std::string& keyframe_dirs, int repeats) {
  DescriptorCostOptions options;
  options.keyframe_files = KeyframeFilesIn(keyframe_dirs);
  options.repeats = repeats;
  auto result = MeasureDescriptorCost(options);
  if (!result.ok()) {
    std::cerr << "dslam-experiment features: " << result.message() << "\n";
    return 1;
  }
  const std::string report = FormatDescriptorCost(*result);
  std::ofstream(out + "/features.md") << report;
  std::cout << report;
  return 0;
}

// The jump and covered-lens scenarios with the given enode flags (reloc.md).
int RunReloc(const Options& o) {
  RelocRunOptions r;
  r.bin_dir = o.bin;
  r.out_dir = o.out;
  r.seed = o.seed;
  r.enode_args = SplitWords(o.enode_args);
  auto outcomes = RunRelocalisation(r);
  if (!outcomes.ok()) {
    std::cerr << "dslam-experiment reloc: " << outcomes.message() << "\n";
    return 1;
  }
  const std::string report = "Relocalisation, enode flags '" + o.enode_args + "':\n\n" +
                             FormatRelocalisation(*outcomes);
  std::ofstream(o.out + "/reloc.md") << report;
  std::cout << report;
  return 0;
}

int RunReal(const Options& o) {
  RealExperimentOptions r;
  r.bin_dir = o.bin;
  r.out_dir = o.out;
  r.runs = o.runs;
  r.realtime = o.realtime;
  r.enode_args = SplitWords(o.enode_args);
  r.mnode_args = SplitWords(o.mnode_args);
  if (o.dataset.empty() == o.agents.empty()) {
    std::cerr << "dslam-experiment real: give either --dataset with --segments, or --agent (twice or more)\n";
    return 1;
  }
  if (!o.dataset.empty()) {
    auto segments = ParseSegments(o.segments);
    if (!segments.ok()) {
      std::cerr << "dslam-experiment real: " << segments.message() << "\n";
      return 1;
    }
    for (const auto& [first, last] : *segments) {
      RealAgent a;
      a.dataset = o.dataset;
      a.format = o.format;
      a.calib = o.calib;
      a.groundtruth = o.groundtruth;
      a.first = first;
      a.last = last;
      r.agents.push_back(a);
    }
  }
  for (const std::string& spec : o.agents) {
    auto a = ParseAgentSpec(spec);
    if (!a.ok()) {
      std::cerr << "dslam-experiment real: " << a.message() << "\n";
      return 1;
    }
    a->calib = o.calib;
    r.agents.push_back(*a);
  }
  for (RealAgent& a : r.agents)
    if (auto s = ResolveAgent(&a); !s.ok()) {
      std::cerr << "dslam-experiment real: " << s.message() << "\n";
      return 1;
    }
  return RunRealExperiment(r);
}

}  // namespace
}  // namespace dslam::tools

int main(int argc, char** argv) {
  using namespace dslam;
  common::InitLogging(argv[0]);
  const std::string command = argc > 1 ? argv[1] : "";
  if (command != "merge" && command != "ate" && command != "demo" && command != "recall" && command != "real" &&
      command != "features" && command != "reloc") {
    std::cout << "Usage: dslam-experiment demo|merge|ate|real|recall|features|reloc [flags] (--help for the flags)\n"
                 "  demo   one collaborative run (the main job), scored and explained\n"
                 "  merge  Experiment I: merge success and the merged transform's error\n"
                 "  ate    Experiment II: merged keyframe trajectories against ground truth\n"
                 "  real   Experiment III: collaborative runs on recorded sequences, scored\n"
                 "  recall the mnode's overlap recall over viewpoint and scale, false positives\n"
                 "  features  SIFT and ORB detection + description time, keyframe bytes on the wire\n"
                 "  reloc  relocalisation after a jump and a covered lens\n";
    return command == "--help" || command == "-h" ? 0 : 1;
  }
  tools::Options o;
  tools::RecallBenchmarkOptions recall;
  std::string descriptor = "sift", keyframe_dirs, sequence_pair;
  tools::SequencePairOptions sequence_pairs;
  int repeats = 3;
  o.bin = fs::path(fs::read_symlink("/proc/self/exe")).parent_path().string();
  common::FlagParser flags("dslam-experiment " + command, "Runs mnode + two enodes per trial and reports.");
  flags.Add("out", &o.out, "output folder (report, per-trial outputs, rendered data cache)");
  flags.Add("bin", &o.bin, "folder with enode, mnode and dslam-render");
  flags.Add("seed", &o.seed, "scene seed of the first trial");
  flags.Add("seconds", &o.seconds, "length of each rendered sequence");
  flags.Add("enode-args", &o.enode_args, "extra flags for every enode, space separated (ablations)");
  flags.Add("mnode-args", &o.mnode_args, "extra flags for the mnode, space separated");
  if (command == "demo") {
    o.out = "out/main-job";
    flags.Add("pair", &o.pair, "two sequences, comma separated");
    flags.Add("ar-scripts", &o.ar_script_dir, "folder with node1.ar and node2.ar (AR objects to place)");
  } else if (command == "merge") {
    flags.Add("trials", &o.trials, "number of trials");
    flags.AddSwitch("resume", &o.resume,
                    "keep the trials already in --out's merge_trials.csv (same seeds) and run only "
                    "the missing ones (continues a stopped experiment)");
    flags.Add("pair", &o.pair, "two sequences, comma separated");
    flags.Add("ok-translation", &o.ok_translation_m, "a correct merge is within this, metres");
    flags.Add("ok-rotation", &o.ok_rotation_deg, "... and within this, degrees");
  } else if (command == "real") {
    o.out = "out/experiment3";
    o.runs = 1;
    flags.Add("dataset", &o.dataset, "agents as segments of this one sequence (with --segments)");
    flags.Add("format", &o.format, "kitti | euroc | tum (default: from the layout)");
    flags.Add("calib", &o.calib,
              "calibration for every agent (default: the layout's calib.txt, mav0/cam0/sensor.yaml, camera.yaml)");
    flags.Add("groundtruth", &o.groundtruth, "with --dataset: ground-truth file (default: from the layout)");
    flags.Add("segments", &o.segments, "frame ranges of --dataset, one agent each: 0-59,40-99[,...]");
    flags.AddRepeated("agent", &o.agents,
                      "an agent on a sequence of its own, DIR[:format[:groundtruth]]; all in one "
                      "ground-truth frame");
    flags.AddSwitch("realtime", &o.realtime, "enodes replay at the camera rate (enode --realtime)");
    flags.Add("runs", &o.runs, "repetitions (medians and ranges are reported)");
  } else if (command == "recall") {
    o.out = "out/recall";
    flags.Add("pairs", &recall.shared_pairs, "pairs of views sharing a table region");
    flags.Add("disjoint", &recall.disjoint_pairs,
              "disjoint pairs of each kind (across two scenes; within one scene)");
    flags.Add("threads", &recall.threads, "worker threads (rendering, decisions)");
    flags.Add("min-shared", &recall.min_shared, "shared fraction of the pairs in the tables");
    flags.Add("texture-dir", &recall.texture_dir, "photographs as scene textures (dslam-render's)");
    flags.Add("max-features", &recall.features.max_features,
              "SIFT features per keyframe before the wire (enode --max-features)");
    // Alternatives to measure against the defaults (docs/backend.md).
    flags.Add("wire-features", &recall.codec.depth.max_features,
              "features a keyframe keeps on the wire (0 = all)");
    flags.Add("descriptor-bits", &recall.codec.depth.descriptor_bits, "SIFT bits per component on the wire");
    flags.Add("ratio", &recall.detector.database.ratio, "the mnode database's ratio test");
    flags.Add("min-inliers", &recall.detector.min_inliers, "RANSAC inliers the mnode needs (more than)");
    flags.Add("descriptor", &descriptor, "sift | orb (enode --descriptor)");
    flags.Add("orb-ratio", &recall.detector.orb_ratio, "with --descriptor orb: the database's ratio test");
    flags.Add("orb-min-inliers", &recall.detector.orb_min_inliers,
              "with --descriptor orb: RANSAC inliers the mnode needs (more than)");
    flags.Add("sequences", &sequence_pair,
              "instead of the benchmark: keyframe pairs along two dslam-render sequences, 'A,B' "
              "(views every --step seconds over --seconds)");
    flags.Add("step", &sequence_pairs.step_s, "with --sequences: seconds between views");
  } else if (command == "features") {
    o.out = "out/features";
    flags.Add("keyframes", &keyframe_dirs, "folders of keyframe files (enode --dump-keyframes), comma separated");
    flags.Add("repeats", &repeats, "timed extractions per keyframe and descriptor");
  } else if (command == "reloc") {
    o.out = "out/reloc";
  } else {
    flags.Add("runs", &o.runs, "runs per pair (the median is reported)");
    flags.Add("pairs", &o.pairs, "pairs 'A,B;C,D'");
  }
  const auto status = flags.Parse(argc, argv, 2);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!status.ok()) {
    std::cerr << "dslam-experiment: " << status.message() << "\n";
    return 1;
  }
  fs::create_directories(o.out);
  if (command == "recall") {
    if (descriptor != "sift" && descriptor != "orb") {
      std::cerr << "dslam-experiment: --descriptor must be sift or orb\n";
      return 1;
    }
    recall.features.type = descriptor == "orb" ? common::DescriptorType::kOrb : common::DescriptorType::kSift;
    recall.detector.database.type = recall.features.type;
    recall.seed = static_cast<uint32_t>(o.seed);
    recall.features.max_detections = 4 * recall.features.max_features;
    if (!sequence_pair.empty()) {
      const size_t comma = sequence_pair.find(',');
      if (comma == std::string::npos) {
        std::cerr << "dslam-experiment: --sequences needs two names, 'A,B'\n";
        return 1;
      }
      sequence_pairs.sequence_a = sequence_pair.substr(0, comma);
      sequence_pairs.sequence_b = sequence_pair.substr(comma + 1);
      sequence_pairs.seconds = o.seconds;
      return tools::RunSequencePairExperiment(o.out, sequence_pairs, recall);
    }
    return tools::RunRecallExperiment(o.out, recall);
  }
  if (command == "demo") return tools::RunDemo(o);
  if (command == "features") return tools::RunFeatureCost(o.out, keyframe_dirs, repeats);
  if (command == "reloc") return tools::RunReloc(o);
  if (command == "real") return tools::RunReal(o);
  return command == "merge" ? tools::RunMergeExperiment(o) : tools::RunAteExperiment(o);
}
