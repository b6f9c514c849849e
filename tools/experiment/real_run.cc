#include "experiment/real_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include <Eigen/Geometry>

#include "common/core/json.h"
#include "experiment/collab_run.h"
#include "experiment/real_score.h"
#include "experiment/report_plot.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

bool IsFile(const std::string& p) { return fs::is_regular_file(p); }

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<bool> JsonBool(const std::string& text, const std::string& key) {
  const auto k = text.find("\"" + key + "\"");
  if (k == std::string::npos) return std::nullopt;
  const auto colon = text.find(':', k);
  if (colon == std::string::npos) return std::nullopt;
  const auto value = text.find_first_not_of(' ', colon + 1);
  return value != std::string::npos && text.compare(value, 4, "true") == 0;
}

std::string JsonString(const std::string& text, const std::string& key) {
  const auto k = text.find("\"" + key + "\"");
  if (k == std::string::npos) return "";
  const auto open = text.find('"', text.find(':', k) + 1);
  if (open == std::string::npos) return "";
  std::string out;
  for (size_t i = open + 1; i < text.size() && text[i] != '"'; ++i) {
    if (text[i] == '\\' && i + 1 < text.size()) ++i;
    out += text[i];
  }
  return out;
}

// A number for JSON; "null" for what was not measured (negative = not measured).
std::string Num(double v, bool measured = true) {
  if (!measured || !std::isfinite(v)) return "null";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// The body-from-camera transform T_BS of an EuRoC sensor.yaml.
common::Result<common::Rigid3d> ReadBodyFromCamera(const std::string& path) {
  const std::string text = ReadAll(path);
  const auto at = text.find("T_BS:");
  const auto data = text.find("data:", at == std::string::npos ? 0 : at);
  const auto open = text.find('[', data == std::string::npos ? 0 : data);
  const auto close = text.find(']', open == std::string::npos ? 0 : open);
  if (at == std::string::npos || data == std::string::npos || open == std::string::npos ||
      close == std::string::npos)
    return common::Status::Error(path + ": no T_BS (camera in the body frame)");
  std::string body = text.substr(open + 1, close - open - 1);
  std::replace(body.begin(), body.end(), ',', ' ');
  std::istringstream in(body);
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  if (v.size() != 16) return common::Status::Error(path + ": T_BS needs 16 numbers");
  Eigen::Matrix3d r;
  r << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
  return common::Rigid3d(Eigen::Quaterniond(r).normalized(), Eigen::Vector3d(v[3], v[7], v[11]));
}

std::string FirstExisting(const std::vector<std::string>& candidates) {
  for (const auto& c : candidates)
    if (IsFile(c)) return c;
  return "";
}

}  // namespace

common::Result<std::vector<std::pair<int, int>>> ParseSegments(const std::string& text) {
  std::vector<std::pair<int, int>> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    int first = 0, last = 0;
    char dash = 0, extra = 0;
    std::istringstream f(item);
    if (!(f >> first >> dash >> last) || dash != '-' || (f >> extra) || first < 0 || last < first)
      return common::Status::Error("segment '" + item + "': expected FIRST-LAST frame indices, e.g. 0-59");
    out.emplace_back(first, last);
  }
  if (out.size() < 2) return common::Status::Error("--segments needs at least two segments, e.g. 0-59,40-99");
  return out;
}

common::Result<std::string> DetectFormat(const std::string& dir) {
  if (IsFile(dir + "/mav0/cam0/data.csv")) return std::string("euroc");
  if (IsFile(dir + "/times.txt") && fs::is_directory(dir + "/image_0")) return std::string("kitti");
  if (IsFile(dir + "/rgb.txt")) return std::string("tum");
  return common::Status::Error(dir + ": not a KITTI (image_0/, times.txt), EuRoC (mav0/cam0/data.csv) or TUM "
                               "(rgb.txt) sequence; give the format as DIR:format");
}

common::Result<RealAgent> ParseAgentSpec(const std::string& spec) {
  RealAgent a;
  std::vector<std::string> parts;
  std::stringstream in(spec);
  for (std::string p; std::getline(in, p, ':');) parts.push_back(p);
  if (parts.empty() || parts[0].empty() || parts.size() > 3)
    return common::Status::Error("--agent '" + spec + "': expected DIR[:format[:groundtruth]]");
  a.dataset = parts[0];
  if (parts.size() > 1) a.format = parts[1];
  if (parts.size() > 2) a.groundtruth = parts[2];
  return a;
}

common::Status ResolveAgent(RealAgent* a) {
  if (!fs::is_directory(a->dataset)) return common::Status::Error("no sequence folder " + a->dataset);
  if (a->format.empty()) {
    auto format = DetectFormat(a->dataset);
    if (!format.ok()) return format.status();
    a->format = *format;
  }
  const std::string& d = a->dataset;
  if (a->format == "kitti") {
    const std::string seq = fs::path(d).lexically_normal().filename().string();
    if (a->calib.empty()) a->calib = d + "/calib.txt";
    if (a->groundtruth.empty())
      a->groundtruth = FirstExisting({d + "/poses.txt", d + "/../../poses/" + seq + ".txt"});
  } else if (a->format == "euroc") {
    if (a->calib.empty()) a->calib = d + "/mav0/cam0/sensor.yaml";
    if (a->groundtruth.empty())
      a->groundtruth = FirstExisting({d + "/mav0/state_groundtruth_estimate0/data.csv", d + "/groundtruth_body.txt"});
  } else if (a->format == "tum") {
    if (a->calib.empty()) a->calib = d + "/camera.yaml";
    if (a->groundtruth.empty()) a->groundtruth = FirstExisting({d + "/groundtruth.txt"});
  } else {
    return common::Status::Error(d + ": format '" + a->format + "' is not kitti, euroc or tum");
  }
  if (!IsFile(a->calib)) return common::Status::Error(d + ": no calibration " + a->calib + " (--calib FILE)");
  if (a->groundtruth.empty() || !IsFile(a->groundtruth))
    return common::Status::Error(d + ": no ground truth found for this " + a->format +
                                 " layout (give it as DIR:format:FILE or --groundtruth FILE)");
  return common::Status::Ok();
}

common::Result<std::vector<double>> FrameTimes(const RealAgent& a) {
  if (a.format == "kitti") return common::ReadTimes(a.dataset + "/times.txt");
  const std::string list = a.format == "euroc" ? a.dataset + "/mav0/cam0/data.csv" : a.dataset + "/rgb.txt";
  std::ifstream in(list);
  if (!in) return common::Status::Error("cannot open " + list);
  std::vector<double> times;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const double t = std::strtod(line.c_str(), nullptr);
    times.push_back(a.format == "euroc" ? t * 1e-9 : t);
  }
  return times;
}

common::Result<common::Trajectory> LoadAgentGroundTruth(const RealAgent& a) {
  common::Result<common::Trajectory> gt = common::Status::Error("unread");
  if (a.format == "kitti") {
    gt = common::ReadKittiPoses(a.groundtruth, a.dataset + "/times.txt");
  } else if (a.format == "euroc") {
    auto body_from_cam = ReadBodyFromCamera(IsFile(a.calib) && ReadAll(a.calib).find("T_BS") != std::string::npos
                                                ? a.calib
                                                : a.dataset + "/mav0/cam0/sensor.yaml");
    if (!body_from_cam.ok()) return body_from_cam.status();
    gt = common::ReadEurocGroundTruth(a.groundtruth, *body_from_cam);
  } else {
    gt = common::ReadTumTrajectory(a.groundtruth);
  }
  if (!gt.ok()) return gt.status();
  auto times = FrameTimes(a);
  if (!times.ok()) return times.status();
  if (times->empty() || a.first >= static_cast<int>(times->size()))
    return common::Status::Error(a.dataset + ": no frame " + std::to_string(a.first));
  const double t0 = (*times)[a.first] - 1e-3;
  const double t1 =
      (*times)[a.last < 0 ? times->size() - 1 : std::min<size_t>(a.last, times->size() - 1)] + 1e-3;
  common::Trajectory out;
  for (const auto& p : *gt)
    if (p.timestamp_s >= t0 && p.timestamp_s <= t1) out.push_back(p);
  if (out.size() < 3) return common::Status::Error(a.groundtruth + ": fewer than 3 poses in the agent's frames");
  return out;
}

namespace {

// What one enode did in one run, from its exit code, stats.json and the mnode's records.
struct NodeRun {
  int exit_code = 0;
  bool initialised = false;
  std::string init_message;
  double own_ate_m = -1, own_ate_pct = -1, own_path_m = 0;
  double merged_ate_m = -1, merged_ate_pct = -1;
  int keyframes = -1, peer_keyframes = -1;  // own keyframes; peers' held after the merge
  int loop_closures = -1, mnode_loop_closures = 0, tracking_losses = -1, submaps = -1;
  double bytes_to_mnode = -1, bytes_sent = -1, bytes_per_keyframe = -1;
  double keyframe_bytes_median = -1, keyframe_bytes_p95 = -1;
  std::optional<MergedAte> merged;  // for the plot
};

struct RunRecord {
  int exit_mnode = 0;
  std::vector<NodeRun> nodes;
  std::vector<MergeScore> merges;  // scored
  int merges_ordered = 0;
  std::vector<std::string> notes;
  double mnode_ms_median = -1, mnode_ms_p95 = -1;
  double joint_path_m = 0;
};

std::string AgentLabel(const RealAgent& a) {
  std::string label = fs::path(a.dataset).lexically_normal().filename().string() + " (" + a.format;
  if (a.first != 0 || a.last >= 0)
    label += ", frames " + std::to_string(a.first) + "-" + (a.last >= 0 ? std::to_string(a.last) : "end");
  return label + ")";
}

void ReadMnodeRecords(const std::string& mnode_dir, RunRecord* r) {
  std::ifstream events(mnode_dir + "/events.jsonl");
  for (std::string line; std::getline(events, line);) {
    if (line.find("\"event\": \"loop_closure\"") != std::string::npos) {
      const int node = static_cast<int>(JsonNumber(line, "node").value_or(0));
      if (node >= 1 && node <= static_cast<int>(r->nodes.size())) ++r->nodes[node - 1].mnode_loop_closures;
    } else if (line.find("\"event\": \"mnode_stopped\"") != std::string::npos) {
      r->mnode_ms_median = JsonNumber(line, "match_ms_median").value_or(-1);
      r->mnode_ms_p95 = JsonNumber(line, "match_ms_p95").value_or(-1);
    }
  }
  // Bytes each enode sent the mnode (its status file, written once more at the stop).
  const std::string status = ReadAll(mnode_dir + "/status.json");
  const auto nodes_at = status.find("\"nodes\"");
  for (size_t n = 1; n <= r->nodes.size() && nodes_at != std::string::npos; ++n) {
    const auto at = status.find("\"node\": " + std::to_string(n) + ",", nodes_at);
    if (at == std::string::npos) continue;
    r->nodes[n - 1].bytes_to_mnode = JsonNumber(status, "bytes_received", at).value_or(-1);
  }
}

void ReadEnodeStats(const std::string& out, NodeRun* n) {
  const std::string stats = ReadAll(out + "/stats.json");
  if (stats.empty()) return;
  n->initialised = JsonBool(stats, "initialised").value_or(false);
  n->init_message = JsonString(stats, "init_message");
  n->keyframes = static_cast<int>(JsonNumber(stats, "keyframes").value_or(-1));
  n->loop_closures = static_cast<int>(JsonNumber(stats, "loop_closures").value_or(-1));
  n->tracking_losses = static_cast<int>(JsonNumber(stats, "tracking_lost").value_or(-1));
  n->submaps = static_cast<int>(JsonNumber(stats, "submaps").value_or(-1));
  n->keyframe_bytes_median = JsonNumber(stats, "keyframe_bytes_median").value_or(-1);
  n->keyframe_bytes_p95 = JsonNumber(stats, "keyframe_bytes_p95").value_or(-1);
  const auto rate = JsonNumber(stats, "bytes_per_s"), elapsed = JsonNumber(stats, "elapsed_s");
  if (rate && elapsed) n->bytes_sent = *rate * *elapsed;  // to the mnode and the peers
}

common::Trajectory ReadOr(const std::string& path, const std::string& fallback) {
  auto t = common::ReadTumTrajectory(IsFile(path) ? path : fallback);
  return t.ok() ? *t : common::Trajectory();
}

// One run: processes, then its scores.
common::Result<RunRecord> RunOnce(const RealExperimentOptions& o, const std::vector<common::Trajectory>& gts,
                                  const std::string& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir + "/mnode");
  std::vector<EnodeLaunch> launches;
  for (size_t k = 0; k < o.agents.size(); ++k) {
    const RealAgent& a = o.agents[k];
    EnodeLaunch e;
    e.args = {"--dataset", a.dataset, "--format", a.format, "--calib", a.calib, "--out",
              dir + "/enode" + std::to_string(k + 1), "--first", std::to_string(a.first),
              "--last", std::to_string(a.last)};
    if (o.realtime) e.args.push_back("--realtime");
    e.args.insert(e.args.end(), o.enode_args.begin(), o.enode_args.end());
    e.log = dir + "/enode" + std::to_string(k + 1) + ".log";
    launches.push_back(std::move(e));
  }
  std::vector<std::string> mnode_args = {"--status-file", dir + "/mnode/status.json"};
  mnode_args.insert(mnode_args.end(), o.mnode_args.begin(), o.mnode_args.end());
  auto processes = RunMnodeAndEnodes(o.bin_dir, dir + "/mnode", mnode_args, launches, dir + "/mnode.log");
  if (!processes.ok()) return processes.status();

  RunRecord r;
  r.exit_mnode = processes->exit_mnode;
  r.nodes.resize(o.agents.size());
  std::vector<AgentTrajectories> agents(o.agents.size());
  for (size_t k = 0; k < o.agents.size(); ++k) {
    const std::string out = dir + "/enode" + std::to_string(k + 1);
    NodeRun& n = r.nodes[k];
    n.exit_code = processes->exit_enodes[k];
    ReadEnodeStats(out, &n);
    agents[k].gt = gts[k];
    agents[k].source = fs::weakly_canonical(o.agents[k].dataset).string();
    agents[k].own = ReadOr(out + "/own_keyframes.tum", out + "/keyframes.tum");
    agents[k].merged = ReadOr(out + "/keyframes.tum", "");
    const std::string name = "node " + std::to_string(k + 1) + " (" + AgentLabel(o.agents[k]) + ")";
    if (!n.initialised)
      r.notes.push_back(name + ": no initialisation" +
                        (n.init_message.empty() ? std::string() : ": " + n.init_message));
    if (n.exit_code != 0 && n.exit_code != 3)
      r.notes.push_back(name + ": enode exited with " + std::to_string(n.exit_code) + " (" + out + ".log)");
  }
  ReadMnodeRecords(dir + "/mnode", &r);
  r.joint_path_m = JointPathLength(agents);
  for (size_t k = 0; k < agents.size(); ++k) {
    NodeRun& n = r.nodes[k];
    if (n.bytes_to_mnode >= 0 && n.keyframes > 0) n.bytes_per_keyframe = n.bytes_to_mnode / n.keyframes;
    n.own_path_m = PathLength(agents[k].gt);
    if (agents[k].own.empty()) continue;
    auto own = common::ComputeAte(common::Associate(agents[k].gt, agents[k].own, o.max_dt_s), common::Alignment::kSim3);
    if (own.ok()) {
      n.own_ate_m = own->stats.rmse;
      n.own_ate_pct = n.own_path_m > 0 ? 100 * n.own_ate_m / n.own_path_m : -1;
    }
    auto merged = ComputeMergedAte(agents, k, o.max_dt_s);
    if (merged.ok()) {
      n.merged_ate_m = merged->ate.stats.rmse;
      n.merged_ate_pct = r.joint_path_m > 0 ? 100 * n.merged_ate_m / r.joint_path_m : -1;
      n.peer_keyframes = merged->peers;
      n.merged = std::move(*merged);
    }
  }
  auto events = ReadMergeEvents(dir + "/mnode/events.jsonl");
  if (!events.ok()) return events.status();
  r.merges_ordered = static_cast<int>(events->size());
  for (const MergeEvent& e : *events) {
    auto s = ScoreMergeEvent(agents, e, r.joint_path_m, o.max_dt_s);
    if (s.ok())
      r.merges.push_back(*s);
    else
      r.notes.push_back("merge not scored: " + s.message());
  }
  return r;
}

// Median over the runs of one figure (negative = not measured in that run).
Spread Over(const std::vector<RunRecord>& runs, const std::function<double(const RunRecord&)>& get) {
  std::vector<double> v;
  for (const auto& r : runs)
    if (const double x = get(r); x >= 0) v.push_back(x);
  return SpreadOf(v);
}

std::string SpreadJson(const Spread& s) {
  return "{\"median\": " + Num(s.median, s.n > 0) + ", \"min\": " + Num(s.min, s.n > 0) +
         ", \"max\": " + Num(s.max, s.n > 0) + ", \"runs\": " + std::to_string(s.n) + "}";
}

std::string SpreadText(const Spread& s, int decimals) {
  if (s.n == 0) return "-";
  std::string t = Fixed(s.median, decimals);
  if (s.n > 1) t += " [" + Fixed(s.min, decimals) + ", " + Fixed(s.max, decimals) + "]";
  return t;
}

void PlotNodes(const RealExperimentOptions& o, const std::vector<common::Trajectory>& gts, const RunRecord& r,
               const std::string& dir, std::vector<std::string>* figures) {
  std::vector<std::vector<Eigen::Vector3d>> paths;
  for (const auto& gt : gts) {
    paths.emplace_back();
    for (const auto& p : gt) paths.back().push_back(p.world_from_cam.translation);
  }
  for (size_t k = 0; k < r.nodes.size(); ++k) {
    const NodeRun& n = r.nodes[k];
    if (!n.merged) continue;
    MapFigure f;
    f.title = "node " + std::to_string(k + 1) + " " + AgentLabel(o.agents[k]) + ": merged keyframe ATE " +
              Fixed(n.merged_ate_pct, 2) + " % of " + Fixed(r.joint_path_m, 1) + " m";
    f.ground_truth = paths;
    for (const auto& p : n.merged->own_pairs) f.own.push_back(p.est.translation);
    for (const auto& p : n.merged->peer_pairs) f.peers.push_back(p.est.translation);
    const std::string png = dir + "/enode" + std::to_string(k + 1) + "_map.png";
    if (auto s = PlotMapFromAbove(f, png); !s.ok()) {
      std::cerr << s.message() << "\n";
      continue;
    }
    const std::string name = "experiment3_node" + std::to_string(k + 1) + ".png";
    std::error_code ec;
    fs::copy_file(png, o.out_dir + "/" + name, fs::copy_options::overwrite_existing, ec);
    figures->push_back(name);
  }
}

}  // namespace

int RunRealExperiment(const RealExperimentOptions& o) {
  if (o.agents.size() < 2) {
    std::cerr << "dslam-experiment real: needs two agents or more (--segments or --agent)\n";
    return 1;
  }
  fs::create_directories(o.out_dir);
  std::vector<common::Trajectory> gts;
  for (const RealAgent& a : o.agents) {
    auto gt = LoadAgentGroundTruth(a);
    if (!gt.ok()) {
      std::cerr << "dslam-experiment real: " << gt.message() << "\n";
      return 1;
    }
    gts.push_back(*gt);
  }
  std::vector<RunRecord> runs;
  for (int k = 0; k < o.runs; ++k) {
    auto r = RunOnce(o, gts, o.out_dir + "/run" + std::to_string(k));
    if (!r.ok()) {
      std::cerr << "dslam-experiment real: run " << k << ": " << r.message() << "\n";
      return 1;
    }
    std::fprintf(stderr, "run %d/%d: %s\n", k + 1, o.runs,
                 r->merges.empty() ? (r->merges_ordered ? "merged (not scored)" : "no merge")
                                   : ("merged after " + Fixed(r->merges[0].time_s, 1) + " s, error " +
                                      Fixed(r->merges[0].translation_pct, 2) + " %, " +
                                      Fixed(r->merges[0].rotation_deg, 2) + " deg")
                                         .c_str());
    for (const auto& note : r->notes) std::fprintf(stderr, "  %s\n", note.c_str());
    runs.push_back(std::move(*r));
  }

  // Figures over the runs: the first merge of each run; medians, ranges.
  int merged_runs = 0;
  for (const auto& r : runs) merged_runs += r.merges_ordered > 0;
  const bool merged = 2 * merged_runs > o.runs;  // the median of the runs
  auto first_merge = [](double MergeScore::*field) {
    return [field](const RunRecord& r) { return r.merges.empty() ? -1.0 : r.merges.front().*field; };
  };
  const Spread m_time = Over(runs, first_merge(&MergeScore::time_s));
  const Spread m_pct = Over(runs, first_merge(&MergeScore::translation_pct));
  const Spread m_m = Over(runs, first_merge(&MergeScore::translation_m));
  const Spread m_deg = Over(runs, first_merge(&MergeScore::rotation_deg));
  const Spread m_scale = Over(runs, first_merge(&MergeScore::scale_pct));
  const Spread m_pairs = Over(runs, [](const RunRecord& r) { return r.merges.empty() ? -1.0 : r.merges[0].keyframe_pairs; });
  const Spread m_inliers = Over(runs, [](const RunRecord& r) { return r.merges.empty() ? -1.0 : r.merges[0].inlier_points; });
  const Spread mnode_median = Over(runs, [](const RunRecord& r) { return r.mnode_ms_median; });
  const Spread mnode_p95 = Over(runs, [](const RunRecord& r) { return r.mnode_ms_p95; });
  const double joint_path_m = runs.front().joint_path_m;

  struct NodeFigures {
    Spread own_pct, own_m, merged_pct, merged_m, keyframes, peers, loops, mnode_loops, lost, submaps,
        to_mnode, sent, per_kf, kf_median;
    int initialised_runs = 0;
    std::string init_message;
  };
  std::vector<NodeFigures> nf(o.agents.size());
  for (size_t k = 0; k < nf.size(); ++k) {
    auto node = [k](double NodeRun::*field) {
      return [k, field](const RunRecord& r) { return r.nodes[k].*field; };
    };
    auto count = [k](int NodeRun::*field) {
      return [k, field](const RunRecord& r) { return static_cast<double>(r.nodes[k].*field); };
    };
    NodeFigures& f = nf[k];
    f.own_pct = Over(runs, node(&NodeRun::own_ate_pct));
    f.own_m = Over(runs, node(&NodeRun::own_ate_m));
    f.merged_pct = Over(runs, node(&NodeRun::merged_ate_pct));
    f.merged_m = Over(runs, node(&NodeRun::merged_ate_m));
    f.keyframes = Over(runs, count(&NodeRun::keyframes));
    f.peers = Over(runs, count(&NodeRun::peer_keyframes));
    f.loops = Over(runs, count(&NodeRun::loop_closures));
    f.mnode_loops = Over(runs, count(&NodeRun::mnode_loop_closures));
    f.lost = Over(runs, count(&NodeRun::tracking_losses));
    f.submaps = Over(runs, count(&NodeRun::submaps));
    f.to_mnode = Over(runs, node(&NodeRun::bytes_to_mnode));
    f.sent = Over(runs, node(&NodeRun::bytes_sent));
    f.per_kf = Over(runs, node(&NodeRun::bytes_per_keyframe));
    f.kf_median = Over(runs, node(&NodeRun::keyframe_bytes_median));
    for (const auto& r : runs) {
      f.initialised_runs += r.nodes[k].initialised;
      if (!r.nodes[k].initialised && f.init_message.empty()) f.init_message = r.nodes[k].init_message;
    }
  }

  // Plots: the first run that merged (else the first run).
  size_t shown = 0;
  for (size_t k = 0; k < runs.size(); ++k)
    if (runs[k].merges_ordered > 0) {
      shown = k;
      break;
    }
  std::vector<std::string> figures;
  PlotNodes(o, gts, runs[shown], o.out_dir + "/run" + std::to_string(shown), &figures);

  // experiment3.json
  std::ostringstream js;
  js << "{\n  \"experiment\": \"real\",\n  \"runs\": " << o.runs << ",\n  \"realtime\": "
     << (o.realtime ? "true" : "false") << ",\n  \"joint_path_m\": " << Num(joint_path_m)
     << ",\n  \"merged\": " << (merged ? "true" : "false") << ",\n  \"merged_runs\": " << merged_runs
     << ",\n  \"merge_time_s\": " << Num(m_time.median, m_time.n > 0)
     << ",\n  \"merge_translation_pct\": " << Num(m_pct.median, m_pct.n > 0)
     << ",\n  \"merge_translation_m\": " << Num(m_m.median, m_m.n > 0)
     << ",\n  \"merge_rotation_deg\": " << Num(m_deg.median, m_deg.n > 0)
     << ",\n  \"merge_scale_pct\": " << Num(m_scale.median, m_scale.n > 0)
     << ",\n  \"merge_keyframe_pairs\": " << Num(m_pairs.median, m_pairs.n > 0)
     << ",\n  \"merge_inlier_points\": " << Num(m_inliers.median, m_inliers.n > 0)
     << ",\n  \"mnode_ms_per_keyframe_median\": " << Num(mnode_median.median, mnode_median.n > 0)
     << ",\n  \"mnode_ms_per_keyframe_p95\": " << Num(mnode_p95.median, mnode_p95.n > 0)
     << ",\n  \"spread\": {\"merge_time_s\": " << SpreadJson(m_time)
     << ", \"merge_translation_pct\": " << SpreadJson(m_pct) << ", \"merge_translation_m\": " << SpreadJson(m_m)
     << ", \"merge_rotation_deg\": " << SpreadJson(m_deg) << ", \"merge_scale_pct\": " << SpreadJson(m_scale)
     << "},\n  \"nodes\": [";
  for (size_t k = 0; k < nf.size(); ++k) {
    const NodeFigures& f = nf[k];
    auto med = [](const Spread& s) { return Num(s.median, s.n > 0); };
    js << (k ? ",\n" : "\n") << "    {\"node\": " << k + 1 << ", \"input\": \"" << common::JsonEscape(AgentLabel(o.agents[k]))
       << "\", \"initialised\": " << (2 * f.initialised_runs > o.runs ? "true" : "false")
       << ", \"initialised_runs\": " << f.initialised_runs << ", \"init_message\": \"" << common::JsonEscape(f.init_message)
       << "\", \"own_path_m\": " << Num(runs.front().nodes[k].own_path_m) << ", \"own_ate_pct\": " << med(f.own_pct)
       << ", \"own_ate_m\": " << med(f.own_m) << ", \"merged_ate_pct\": " << med(f.merged_pct)
       << ", \"merged_ate_m\": " << med(f.merged_m) << ", \"keyframes\": " << med(f.keyframes)
       << ", \"peer_keyframes\": " << med(f.peers) << ", \"loop_closures\": " << med(f.loops)
       << ", \"mnode_loop_closures\": " << med(f.mnode_loops) << ", \"tracking_losses\": " << med(f.lost)
       << ", \"submaps\": " << med(f.submaps) << ", \"bytes_to_mnode\": " << med(f.to_mnode)
       << ", \"bytes_sent\": " << med(f.sent) << ", \"bytes_per_keyframe\": " << med(f.per_kf)
       << ", \"keyframe_bytes_median\": " << med(f.kf_median)
       << ", \"spread\": {\"own_ate_pct\": " << SpreadJson(f.own_pct) << ", \"merged_ate_pct\": "
       << SpreadJson(f.merged_pct) << "}}";
  }
  js << "\n  ],\n  \"per_run\": [";
  for (size_t k = 0; k < runs.size(); ++k) {
    const RunRecord& r = runs[k];
    js << (k ? ",\n" : "\n") << "    {\"run\": " << k << ", \"merges_ordered\": " << r.merges_ordered
       << ", \"merges\": [";
    for (size_t m = 0; m < r.merges.size(); ++m) {
      const MergeScore& s = r.merges[m];
      js << (m ? ", " : "") << "{\"node_a\": " << s.node_a << ", \"node_b\": " << s.node_b
         << ", \"time_s\": " << Num(s.time_s) << ", \"keyframe_pairs\": " << s.keyframe_pairs
         << ", \"inlier_points\": " << s.inlier_points << ", \"translation_pct\": " << Num(s.translation_pct)
         << ", \"translation_m\": " << Num(s.translation_m) << ", \"rotation_deg\": " << Num(s.rotation_deg)
         << ", \"scale_pct\": " << Num(s.scale_pct) << "}";
    }
    js << "], \"nodes\": [";
    for (size_t n = 0; n < r.nodes.size(); ++n) {
      const NodeRun& x = r.nodes[n];
      js << (n ? ", " : "") << "{\"exit_code\": " << x.exit_code << ", \"initialised\": "
         << (x.initialised ? "true" : "false") << ", \"own_ate_pct\": " << Num(x.own_ate_pct, x.own_ate_pct >= 0)
         << ", \"merged_ate_pct\": " << Num(x.merged_ate_pct, x.merged_ate_pct >= 0) << "}";
    }
    js << "], \"notes\": [";
    for (size_t n = 0; n < r.notes.size(); ++n) js << (n ? ", " : "") << "\"" << common::JsonEscape(r.notes[n]) << "\"";
    js << "]}";
  }
  js << "\n  ]\n}\n";
  std::ofstream(o.out_dir + "/experiment3.json") << js.str();

  // experiment3.md
  std::ostringstream md;
  md << "# Experiment III: collaborative run on recorded sequences\n\n";
  for (size_t k = 0; k < o.agents.size(); ++k)
    md << "- node " << k + 1 << ": " << AgentLabel(o.agents[k]) << ", " << o.agents[k].dataset << "\n";
  md << "\n" << o.runs << (o.runs == 1 ? " run" : " runs") << (o.realtime ? " at the camera rate" : " as fast as possible")
     << "; joint ground-truth path " << Fixed(joint_path_m, 1) << " m. Figures are medians over the runs"
     << (o.runs > 1 ? ", [min, max] in brackets" : "") << "; errors in % are of the joint path.\n\n";
  md << "## Merge\n\n";
  if (merged_runs == 0) {
    md << "**No merge** in any run.\n\n";
  } else {
    md << "| merged runs | time (s) | keyframe pairs | inlier points | translation (%) | translation (m) | "
          "rotation (deg) | scale (%) |\n|---|---|---|---|---|---|---|---|\n"
       << "| " << merged_runs << "/" << o.runs << " | " << SpreadText(m_time, 1) << " | " << SpreadText(m_pairs, 0)
       << " | " << SpreadText(m_inliers, 0) << " | " << SpreadText(m_pct, 2) << " | " << SpreadText(m_m, 3)
       << " | " << SpreadText(m_deg, 2) << " | " << SpreadText(m_scale, 2) << " |\n\n"
       << "The merged transform's error is E = G_a T_ab G_b^-1 (G_i: Sim(3) aligning node i's own keyframes "
          "to ground truth), at the ground-truth centroid of the keyframes behind the merge.\n\n";
  }
  md << "## Nodes\n\n| node | initialised | own ATE (% of own path) | merged ATE (% of joint path) | keyframes | "
        "peers' keyframes | loop closures (enode / mnode) | tracking losses | sub-maps | bytes to mnode | "
        "bytes per keyframe | bytes sent |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (size_t k = 0; k < nf.size(); ++k) {
    const NodeFigures& f = nf[k];
    md << "| " << k + 1 << " | " << f.initialised_runs << "/" << o.runs << " | " << SpreadText(f.own_pct, 2)
       << " | " << SpreadText(f.merged_pct, 2) << " | " << SpreadText(f.keyframes, 0) << " | "
       << SpreadText(f.peers, 0) << " | " << SpreadText(f.loops, 0) << " / " << SpreadText(f.mnode_loops, 0)
       << " | " << SpreadText(f.lost, 0) << " | " << SpreadText(f.submaps, 0) << " | " << SpreadText(f.to_mnode, 0)
       << " | " << SpreadText(f.per_kf, 0) << " | " << SpreadText(f.sent, 0) << " |\n";
  }
  for (size_t k = 0; k < nf.size(); ++k)
    if (nf[k].initialised_runs < o.runs)
      md << "\n**Node " << k + 1 << ": no initialisation** in " << o.runs - nf[k].initialised_runs << " of " << o.runs
         << " runs" << (nf[k].init_message.empty() ? "" : ": " + nf[k].init_message) << "\n";
  md << "\nmnode matching time per keyframe: median " << SpreadText(mnode_median, 1) << " ms, p95 "
     << SpreadText(mnode_p95, 1) << " ms. Bytes to the mnode are as the mnode counted them; bytes sent are "
        "the enode's total to the mnode and its peers.\n\n## Runs\n\n| run | merges | first merge (s) | "
        "translation (%) | rotation (deg) | scale (%) |";
  for (size_t k = 0; k < nf.size(); ++k) md << " node " << k + 1 << " merged ATE (%) |";
  md << "\n|---|---|---|---|---|---|";
  for (size_t k = 0; k < nf.size(); ++k) md << "---|";
  md << "\n";
  for (size_t k = 0; k < runs.size(); ++k) {
    const RunRecord& r = runs[k];
    const bool s = !r.merges.empty();
    md << "| " << k << " | " << r.merges_ordered << " | " << (s ? Fixed(r.merges[0].time_s, 1) : "-") << " | "
       << (s ? Fixed(r.merges[0].translation_pct, 2) : "-") << " | " << (s ? Fixed(r.merges[0].rotation_deg, 2) : "-")
       << " | " << (s ? Fixed(r.merges[0].scale_pct, 2) : "-") << " |";
    for (const NodeRun& n : r.nodes) md << " " << (n.merged_ate_pct >= 0 ? Fixed(n.merged_ate_pct, 2) : "-") << " |";
    md << "\n";
  }
  bool any_note = false;
  for (size_t k = 0; k < runs.size(); ++k)
    for (const auto& note : runs[k].notes) {
      if (!any_note) md << "\n## Notes\n\n";
      any_note = true;
      md << "- run " << k << ": " << note << "\n";
    }
  if (!figures.empty()) {
    md << "\n## Maps from above (run " << shown << ")\n\nGrey: ground truth; blue: the node's own keyframes; "
          "orange: the peers' keyframes it holds after the merge; all Sim(3)-aligned to ground truth together.\n\n";
    for (const auto& f : figures) md << "![" << f << "](" << f << ")\n";
  }
  std::ofstream(o.out_dir + "/experiment3.md") << md.str();
  std::cout << md.str() << "\noutputs: " << o.out_dir << "/experiment3.md, experiment3.json, run*/\n";
  return 0;
}

}  // namespace dslam::tools
