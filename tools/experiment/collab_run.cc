#include "experiment/collab_run.h"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/eval/merge_eval.h"
#include "common/geometry/umeyama.h"
#include "common/eval/trajectory_eval.h"
#include "experiment/process.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

// Numbers of the JSON array following "key": in `line` (our own event format).
std::vector<double> NumberArray(const std::string& line, const std::string& key, size_t from = 0) {
  std::vector<double> out;
  const auto k = line.find("\"" + key + "\"", from);
  if (k == std::string::npos) return out;
  const auto open = line.find('[', k);
  const auto close = line.find(']', open);
  if (open == std::string::npos || close == std::string::npos) return out;
  std::string body = line.substr(open + 1, close - open - 1);
  for (char& c : body)
    if (c == ',') c = ' ';
  std::istringstream in(body);
  double v;
  while (in >> v) out.push_back(v);
  return out;
}

common::Status Render(const CollabRunOptions& o, const std::string& sequence, const std::string& dir) {
  if (fs::exists(dir + "/groundtruth.txt")) return common::Status::Ok();
  auto pid = Spawn({o.bin_dir + "/dslam-render", "--sequence", sequence, "--out", dir, "--seed",
                    std::to_string(o.seed), "--seconds", std::to_string(o.seconds)},
                   dir + ".log");
  if (!pid.ok()) return pid.status();
  if (WaitFor(*pid) != 0) return common::Status::Error("rendering " + sequence + " failed (" + dir + ".log)");
  return common::Status::Ok();
}

}  // namespace

std::optional<double> JsonNumber(const std::string& line, const std::string& key, size_t from) {
  const auto k = line.find("\"" + key + "\"", from);
  if (k == std::string::npos) return std::nullopt;
  const auto colon = line.find(':', k);
  if (colon == std::string::npos) return std::nullopt;
  return std::strtod(line.c_str() + colon + 1, nullptr);
}

common::Result<std::vector<MergeEvent>> ReadMergeEvents(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::Status::Error("no event log " + path);
  std::vector<MergeEvent> events;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("\"event\": \"merge\"") == std::string::npos) continue;
    MergeEvent e;
    e.t_s = JsonNumber(line, "t").value_or(0);
    e.node_a = static_cast<uint32_t>(JsonNumber(line, "node_a").value_or(0));
    e.node_b = static_cast<uint32_t>(JsonNumber(line, "node_b").value_or(0));
    e.keyframe_pairs = static_cast<int>(JsonNumber(line, "keyframe_pairs").value_or(0));
    e.inlier_points = static_cast<int>(JsonNumber(line, "inlier_points").value_or(0));
    const auto at = line.find("\"map_a_from_map_b\"");
    const auto t = NumberArray(line, "t", at);
    const auto q = NumberArray(line, "q_xyzw", at);
    const auto s = JsonNumber(line, "s", at);
    if (at == std::string::npos || t.size() != 3 || q.size() != 4 || !s)
      return common::Status::Error(path + ": merge event without a readable transform");
    e.map_a_from_map_b = common::Sim3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]),
                                       Eigen::Vector3d(t[0], t[1], t[2]), *s);
    e.timestamps_a = NumberArray(line, "timestamps_a");
    e.timestamps_b = NumberArray(line, "timestamps_b");
    events.push_back(e);
  }
  return events;
}

common::Result<std::optional<MergeEvent>> ReadMergeEvent(const std::string& path) {
  auto events = ReadMergeEvents(path);
  if (!events.ok()) return events.status();
  if (events->empty()) return std::optional<MergeEvent>();
  return std::optional<MergeEvent>(events->front());
}

common::Result<ProcessRun> RunMnodeAndEnodes(const std::string& bin_dir, const std::string& mnode_out,
                                             const std::vector<std::string>& mnode_args,
                                             const std::vector<EnodeLaunch>& enodes,
                                             const std::string& mnode_log) {
  const int port = FreePort();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  std::vector<std::string> mnode_argv = {bin_dir + "/mnode", "--listen", address, "--out", mnode_out};
  mnode_argv.insert(mnode_argv.end(), mnode_args.begin(), mnode_args.end());
  auto mnode = Spawn(mnode_argv, mnode_log);
  if (!mnode.ok()) return mnode.status();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let it bind
  std::vector<pid_t> pids;
  int node = 1;
  for (const EnodeLaunch& e : enodes) {
    std::vector<std::string> argv = {bin_dir + "/enode", "--node-id", std::to_string(node), "--mnode", address};
    argv.insert(argv.end(), e.args.begin(), e.args.end());
    auto pid = Spawn(argv, e.log);
    if (!pid.ok()) {
      Terminate(*mnode);
      for (pid_t p : pids) Terminate(p);
      return pid.status();
    }
    pids.push_back(*pid);
    ++node;
  }
  ProcessRun r;
  for (pid_t p : pids) r.exit_enodes.push_back(WaitFor(p));
  kill(*mnode, SIGTERM);
  r.exit_mnode = WaitFor(*mnode);
  return r;
}

common::Result<CollabRunResult> RunCollaborative(const CollabRunOptions& o) {
  fs::create_directories(o.data_dir);
  fs::create_directories(o.out_dir);
  const std::string tag = "seed" + std::to_string(o.seed) + "-" + std::to_string(static_cast<int>(o.seconds)) + "s";
  const std::string data_a = !o.dataset_a.empty() ? o.dataset_a : o.data_dir + "/" + o.sequence_a + "-" + tag;
  const std::string data_b = o.data_dir + "/" + o.sequence_b + "-" + tag;
  const std::string data_c = o.sequence_c.empty() ? "" : o.data_dir + "/" + o.sequence_c + "-" + tag;
  if (o.dataset_a.empty()) DSLAM_RETURN_IF_ERROR(Render(o, o.sequence_a, data_a));
  DSLAM_RETURN_IF_ERROR(Render(o, o.sequence_b, data_b));
  if (!data_c.empty()) DSLAM_RETURN_IF_ERROR(Render(o, o.sequence_c, data_c));

  CollabRunResult r;
  r.gt_a = data_a + "/groundtruth.txt";
  r.gt_b = data_b + "/groundtruth.txt";
  r.out_a = o.out_dir + "/enode1";
  r.out_b = o.out_dir + "/enode2";
  std::vector<std::pair<std::string, std::string>> nodes = {{data_a, r.out_a}, {data_b, r.out_b}};
  if (!data_c.empty()) {
    r.gt_c = data_c + "/groundtruth.txt";
    r.out_c = o.out_dir + "/enode3";
    nodes.emplace_back(data_c, r.out_c);
  }
  r.events = o.out_dir + "/mnode/events.jsonl";
  std::vector<EnodeLaunch> launches;
  int node = 1;
  for (const auto& [data, out] : nodes) {
    EnodeLaunch e;
    e.args = {"--dataset", data, "--format", "tum", "--calib", data + "/camera.yaml", "--out", out};
    e.args.insert(e.args.end(), o.enode_extra_args.begin(), o.enode_extra_args.end());
    if (static_cast<size_t>(node - 1) < o.per_node_args.size())
      e.args.insert(e.args.end(), o.per_node_args[node - 1].begin(), o.per_node_args[node - 1].end());
    e.log = o.out_dir + "/enode" + std::to_string(node) + ".log";
    launches.push_back(std::move(e));
    ++node;
  }
  auto processes = RunMnodeAndEnodes(o.bin_dir, o.out_dir + "/mnode", o.mnode_extra_args, launches,
                                     o.out_dir + "/mnode.log");
  if (!processes.ok()) return processes.status();
  r.exit_mnode = processes->exit_mnode;
  r.exit_a = processes->exit_enodes[0];
  r.exit_b = processes->exit_enodes[1];
  if (processes->exit_enodes.size() > 2) r.exit_c = processes->exit_enodes[2];
  auto merge = ReadMergeEvent(r.events);
  if (merge.ok()) r.merge = *merge;
  return r;
}

}  // namespace dslam::tools

namespace dslam::tools {

std::vector<Eigen::Vector3d> PositionsAt(const common::Trajectory& gt, const std::vector<double>& times,
                                         double max_dt_s) {
  std::vector<Eigen::Vector3d> out;
  for (double t : times) {
    const common::StampedPose* best = nullptr;
    for (const auto& p : gt)
      if (!best || std::abs(p.timestamp_s - t) < std::abs(best->timestamp_s - t)) best = &p;
    if (best && std::abs(best->timestamp_s - t) < max_dt_s) out.push_back(best->world_from_cam.translation);
  }
  return out;
}

namespace {

double AteOf(const common::Trajectory& gt, const std::string& est_path, double max_dt) {
  auto est = common::ReadTumTrajectory(est_path);
  if (!est.ok()) return -1;
  auto ate = common::ComputeAte(common::Associate(gt, *est, max_dt), common::Alignment::kSim3);
  return ate.ok() ? ate->stats.rmse : -1;
}

// The merge as a node's joined map holds it at the end of the run: the Sim(3) that carries
// node `peer`'s own keyframe positions onto where node `holder` keeps those keyframes
// (holder's peer_keyframes.tum), matched by timestamp: holder_map_from_peer_map.
std::optional<common::Sim3d> FinalMergeTransform(const std::string& holder_dir, const std::string& peer_dir) {
  auto own = common::ReadTumTrajectory(peer_dir + "/own_keyframes.tum");
  auto held = common::ReadTumTrajectory(holder_dir + "/peer_keyframes.tum");
  if (!own.ok() || !held.ok()) return std::nullopt;
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& h : *held)
    for (const auto& o : *own)
      if (std::abs(o.timestamp_s - h.timestamp_s) < 1e-6) {
        src.push_back(o.world_from_cam.translation);
        dst.push_back(h.world_from_cam.translation);
        break;
      }
  if (src.size() < 3) return std::nullopt;
  auto fit = common::AlignUmeyama(src, dst, /*estimate_scale=*/true);
  if (!fit.ok()) return std::nullopt;
  return *fit;
}

}  // namespace

double PathLength(const common::Trajectory& t) {
  double len = 0;
  for (size_t i = 1; i < t.size(); ++i)
    len += (t[i].world_from_cam.translation - t[i - 1].world_from_cam.translation).norm();
  return len;
}

common::Result<common::Trajectory> CombinedGroundTruth(const CollabRunResult& run) {
  auto gt_a = common::ReadTumTrajectory(run.gt_a);
  if (!gt_a.ok()) return gt_a.status();
  auto gt_b = common::ReadTumTrajectory(run.gt_b);
  if (!gt_b.ok()) return gt_b.status();
  common::Trajectory combined = *gt_a;
  combined.insert(combined.end(), gt_b->begin(), gt_b->end());
  return combined;
}

common::Result<RunScore> ScoreRun(const CollabRunResult& run, double max_dt) {
  auto gt_a = common::ReadTumTrajectory(run.gt_a);
  if (!gt_a.ok()) return gt_a.status();
  auto gt_b = common::ReadTumTrajectory(run.gt_b);
  if (!gt_b.ok()) return gt_b.status();
  RunScore score;
  common::Trajectory combined = *gt_a;
  combined.insert(combined.end(), gt_b->begin(), gt_b->end());
  score.combined_length_m = PathLength(*gt_a) + PathLength(*gt_b);
  score.own_ate_a = AteOf(*gt_a, run.out_a + "/own_keyframes.tum", max_dt);
  score.own_ate_b = AteOf(*gt_b, run.out_b + "/own_keyframes.tum", max_dt);
  score.merged_ate_a = AteOf(combined, run.out_a + "/keyframes.tum", max_dt);
  score.merged_ate_b = AteOf(combined, run.out_b + "/keyframes.tum", max_dt);
  if (!run.merge) return score;
  score.merged = true;
  score.merge_time_s = run.merge->t_s;
  auto est_a = common::ReadTumTrajectory(run.out_a + "/own_keyframes.tum");
  if (!est_a.ok()) return est_a.status();
  auto est_b = common::ReadTumTrajectory(run.out_b + "/own_keyframes.tum");
  if (!est_b.ok()) return est_b.status();
  auto c = PositionsAt(*gt_a, run.merge->timestamps_a);
  const auto cb = PositionsAt(*gt_b, run.merge->timestamps_b);
  c.insert(c.end(), cb.begin(), cb.end());
  if (c.empty())
    for (const auto& p : combined) c.push_back(p.world_from_cam.translation);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : c) centroid += p;
  centroid /= static_cast<double>(c.size());
  // i = node b, j = node a: the merge estimates map_a_from_map_b.
  auto err = common::ScoreMerge(*gt_b, *est_b, *gt_a, *est_a, run.merge->map_a_from_map_b, centroid, max_dt);
  if (!err.ok()) return err.status();
  score.translation_m = err->translation_m;
  score.rotation_deg = err->rotation_deg;
  score.scale_error = err->scale;
  // At the end of the run, as each node's joined map places the other: the worse of the two.
  const std::optional<common::Sim3d> a_from_b = FinalMergeTransform(run.out_a, run.out_b);
  const std::optional<common::Sim3d> b_from_a = FinalMergeTransform(run.out_b, run.out_a);
  for (const std::optional<common::Sim3d>& t : {a_from_b, b_from_a ? std::optional<common::Sim3d>(b_from_a->Inverse()) : std::nullopt}) {
    if (!t) continue;
    auto end = common::ScoreMerge(*gt_b, *est_b, *gt_a, *est_a, *t, centroid, max_dt);
    if (!end.ok()) continue;
    score.final_scored = true;
    score.final_translation_m = std::max(score.final_translation_m, end->translation_m);
    score.final_rotation_deg = std::max(score.final_rotation_deg, end->rotation_deg);
  }
  return score;
}

}  // namespace dslam::tools
