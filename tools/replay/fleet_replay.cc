#include "replay/fleet_replay.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "common/core/json.h"
#include "common/core/logging.h"
#include "common/net/endpoint.h"
#include "common/net/mnode_link.h"

namespace dslam::tools {
namespace {
constexpr const char* kModule = "replay";
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// CPU seconds (user + system) and resident MB of a process; false when it is gone.
bool SampleProcess(int pid, double* cpu_s, double* rss_mb) {
  const std::string stat = ReadFile("/proc/" + std::to_string(pid) + "/stat");
  const auto paren = stat.rfind(')');
  if (paren == std::string::npos) return false;
  std::istringstream fields(stat.substr(paren + 2));
  std::string f;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> f; ++i) {  // field 3 is the state
    if (i == 14) utime = std::stod(f);
    if (i == 15) stime = std::stod(f);
  }
  *cpu_s = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  const std::string status = ReadFile("/proc/" + std::to_string(pid) + "/status");
  const auto at = status.find("VmRSS:");
  *rss_mb = at == std::string::npos ? 0 : std::stod(status.substr(at + 6)) / 1024.0;
  return true;
}

struct StatusSample {
  bool ok = false;
  double matched = 0, shed = 0, pending = 0, pending_max = 0;
  double p50 = 0, p95 = 0, max = 0, recent_p95 = 0;
  double merges = 0, loops = 0;
  struct Edge {
    uint32_t a = 0, b = 0;
    int weight = 0;
  };
  std::vector<Edge> edges;
};

StatusSample ReadStatus(const std::string& path) {
  StatusSample s;
  if (path.empty()) return s;
  const std::string json = ReadFile(path);
  const auto matched = JsonNumber(json, "keyframes_matched");
  if (!matched) return s;
  s.ok = true;
  s.matched = *matched;
  s.shed = JsonNumber(json, "shed_queries").value_or(0);  // the first: the mnode's total
  s.pending = JsonNumber(json, "pending_queries").value_or(0);
  s.pending_max = JsonNumber(json, "pending_queries_max").value_or(0);
  s.p50 = JsonNumber(json, "decision_ms_p50").value_or(0);
  s.p95 = JsonNumber(json, "decision_ms_p95").value_or(0);
  s.max = JsonNumber(json, "decision_ms_max").value_or(0);
  s.recent_p95 = JsonNumber(json, "decision_ms_recent_p95").value_or(0);
  s.merges = JsonNumber(json, "merges_issued").value_or(0);
  s.loops = JsonNumber(json, "loop_closures_issued").value_or(0);
  const auto edges = json.find("\"fusion_edges\"");
  for (size_t at = edges; at != std::string::npos;) {
    at = json.find("{\"a\"", at);
    if (at == std::string::npos) break;
    StatusSample::Edge e;
    e.a = static_cast<uint32_t>(JsonNumber(json, "a", at).value_or(0));
    e.b = static_cast<uint32_t>(JsonNumber(json, "b", at).value_or(0));
    e.weight = static_cast<int>(JsonNumber(json, "weight", at).value_or(0));
    s.edges.push_back(e);
    ++at;
  }
  return s;
}

struct TimelineRow {
  double t_s = 0;
  uint64_t sent = 0;
  double cpu_percent = 0, rss_mb = 0;
  StatusSample status;
};

// One send: agent `agent` sends its keyframe number `k` at `t_s` after the start.
struct Send {
  double t_s;
  size_t agent;
  size_t k;
};

std::vector<Send> Schedule(const ReplayOptions& o, const std::vector<RecordedStream>& streams,
                           const std::vector<AgentPlan>& agents) {
  std::mt19937_64 rng(o.seed ^ 0x5eedf1ee7ull);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Send> sends;
  for (size_t i = 0; i < agents.size(); ++i) {
    const AgentPlan& a = agents[i];
    const auto& kfs = streams[a.stream].keyframes;
    // The recorded spacing (a wrap-around or a clock jump counts as the median spacing).
    std::vector<double> gaps;
    for (size_t j = 1; j < kfs.size(); ++j)
      gaps.push_back(kfs[j]->timestamp_s - kfs[j - 1]->timestamp_s);
    std::sort(gaps.begin(), gaps.end());
    const double median_gap = gaps.empty() ? 1.0 : std::max(1e-3, gaps[gaps.size() / 2]);
    const double period = o.rate_kf_s > 0 ? 1.0 / o.rate_kf_s : median_gap / o.speed;
    double t = unit(rng) * period;  // agents do not send in lockstep
    for (size_t k = 0; k < a.keyframes; ++k) {
      if (k > 0) {
        if (o.rate_kf_s > 0) {
          t += period;
        } else {
          const double gap = AgentKeyframe(a, streams, k)->timestamp_s -
                             AgentKeyframe(a, streams, k - 1)->timestamp_s;
          t += (gap > 0 && gap < 10 * median_gap ? gap : median_gap) / o.speed;
        }
      }
      sends.push_back({t, i, k});
    }
  }
  std::stable_sort(sends.begin(), sends.end(),
                   [](const Send& a, const Send& b) { return a.t_s < b.t_s; });
  return sends;
}

std::string Fixed(double v, int digits = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

common::Status ReplayOptions::Check() const {
  if (mnode.empty()) return common::Status::Error("--mnode HOST:PORT is required");
  if (auto e = common::ParseHostPort(mnode); !e.ok()) return e.status().WithContext("--mnode");
  if (!(speed > 0)) return common::Status::Error("--speed must be > 0");
  if (rate_kf_s < 0) return common::Status::Error("--rate must be >= 0");
  if (pose_graph_every < 1) return common::Status::Error("--pose-graph-every must be >= 1");
  if (out_dir.empty()) return common::Status::Error("--out is required");
  if (drain_timeout_s < 0 || settle_s < 0) return common::Status::Error("timeouts must be >= 0");
  return common::Status::Ok();
}

common::Result<ReplayResult> RunReplay(const ReplayOptions& o,
                                       const std::vector<RecordedStream>& streams,
                                       const std::vector<AgentPlan>& agents) {
  DSLAM_RETURN_IF_ERROR(o.Check());
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) return common::Status::Error("cannot create " + o.out_dir + ": " + ec.message());
  const auto endpoint = common::ParseHostPort(o.mnode).value();

  // One link per agent: each its own node, as N enodes would connect.
  std::vector<std::unique_ptr<common::MnodeLink>> links;
  std::atomic<int> merges_received{0};
  for (const AgentPlan& a : agents) {
    auto link = std::make_unique<common::MnodeLink>();
    common::MnodeLink::Handlers handlers;
    handlers.on_merge = [&merges_received](common::MergeCommand) { ++merges_received; };
    handlers.on_loop_closure = [](common::LoopClosureCommand) {};
    common::MnodeLinkOptions link_options;
    link_options.key_file = o.key_file;
    // Replayed agents count merge commands but do not act on them (no peer connects to
    // another), so the merge listener they announce is the discard port, never dialled.
    DSLAM_RETURN_IF_ERROR(
        link->Start(endpoint.host, endpoint.port, a.node, "127.0.0.1:9", handlers, link_options)
            .WithContext("agent " + std::to_string(a.node)));
    links.push_back(std::move(link));
  }
  const auto connect_deadline = Clock::now() + std::chrono::seconds(20);
  for (auto& link : links)
    while (!link->connected()) {
      if (link->failed() || Clock::now() > connect_deadline)
        return common::Status::Error("agents cannot connect to the mnode at " + o.mnode);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  DSLAM_LOG(INFO, kModule) << agents.size() << " agents connected to " << o.mnode;

  // Sampling thread: the mnode's process and status, once a second.
  std::atomic<uint64_t> sent{0};
  std::mutex rows_mutex;
  std::vector<TimelineRow> rows;  // guarded by rows_mutex
  std::mutex stop_mutex;
  std::condition_variable stop_cv;
  bool stop = false;  // guarded by stop_mutex
  const Clock::time_point start = Clock::now();
  std::thread sampler([&] {
    double last_cpu = 0, cpu = 0, rss = 0;
    Clock::time_point last_t = Clock::now();
    if (o.mnode_pid > 0) SampleProcess(o.mnode_pid, &last_cpu, &rss);
    std::unique_lock<std::mutex> lock(stop_mutex);
    while (!stop) {
      stop_cv.wait_for(lock, std::chrono::seconds(1), [&] { return stop; });
      TimelineRow row;
      const Clock::time_point now = Clock::now();
      row.t_s = Seconds(now - start);
      row.sent = sent.load();
      if (o.mnode_pid > 0 && SampleProcess(o.mnode_pid, &cpu, &rss)) {
        row.cpu_percent = 100.0 * (cpu - last_cpu) / std::max(1e-3, Seconds(now - last_t));
        row.rss_mb = rss;
        last_cpu = cpu;
      }
      last_t = now;
      row.status = ReadStatus(o.status_file);
      std::lock_guard<std::mutex> rows_lock(rows_mutex);
      rows.push_back(row);
    }
  });

  ReplayResult result;
  const std::vector<Send> sends = Schedule(o, streams, agents);
  double lag_max_s = 0;
  for (const Send& s : sends) {
    const auto due =
        start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.t_s));
    std::this_thread::sleep_until(due);
    lag_max_s = std::max(lag_max_s, Seconds(Clock::now() - due));
    const AgentPlan& a = agents[s.agent];
    const common::KeyframePtr& recorded = AgentKeyframe(a, streams, s.k);
    const auto pose = streams[a.stream].poses.find(recorded->id);
    const common::Keyframe kf = ReplayedKeyframe(
        *recorded, pose == streams[a.stream].poses.end() ? recorded->map_from_kf : pose->second, a,
        static_cast<uint32_t>(s.k));
    if (links[s.agent]->SendKeyframe(kf))
      ++result.keyframes_sent;
    else
      ++result.keyframes_dropped;
    sent = result.keyframes_sent;
    const size_t count = s.k + 1;
    if (count % static_cast<size_t>(o.pose_graph_every) == 0 || count == a.keyframes)
      links[s.agent]->SendPoseGraph(ReplayedPoseGraph(a, streams, count, count));
  }
  result.replay_s = Seconds(Clock::now() - start);
  DSLAM_LOG(INFO, kModule) << result.keyframes_sent << " keyframes sent in "
                           << Fixed(result.replay_s, 1) << " s (" << result.keyframes_dropped
                           << " dropped by the links, schedule "
                           << "lag at most " << Fixed(lag_max_s * 1000, 1)
                           << " ms); waiting for the mnode";

  // Drain: every keyframe acknowledged, then decided (matched or shed).
  const Clock::time_point replay_end = Clock::now();
  const auto drain_deadline = replay_end + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(o.drain_timeout_s));
  StatusSample status;
  size_t unacked = 0;
  while (Clock::now() < drain_deadline) {
    unacked = 0;
    for (auto& link : links) unacked += link->unacked_messages();
    const bool acked = unacked == 0;
    status = ReadStatus(o.status_file);
    if (acked &&
        (o.status_file.empty() || (status.ok && status.matched + status.shed >=
                                                    static_cast<double>(result.keyframes_sent)))) {
      result.drained = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  result.drain_s = Seconds(Clock::now() - replay_end);
  if (!result.drained)
    DSLAM_LOG(WARNING, kModule) << "the mnode did not decide every keyframe within "
                                << o.drain_timeout_s << " s of the last one: " << unacked
                                << " messages not acknowledged, " << status.matched
                                << " decided and " << status.shed << " shed of "
                                << result.keyframes_sent;
  std::this_thread::sleep_for(std::chrono::duration<double>(o.settle_s));
  {
    std::lock_guard<std::mutex> lock(stop_mutex);
    stop = true;
  }
  stop_cv.notify_all();
  sampler.join();
  status = ReadStatus(o.status_file);
  for (auto& link : links) link->Stop();

  // Scoring.
  FleetScore score;
  bool scored = false;
  if (!o.events_file.empty()) {
    auto events = ReadMergeEvents(o.events_file);
    if (!events.ok()) return events.status();
    auto s = ScoreFleet(streams, agents, *events, o.score);
    if (!s.ok()) return s.status();
    score = std::move(*s);
    scored = true;
  }
  std::map<uint32_t, const AgentPlan*> by_node;
  for (const auto& a : agents) by_node[a.node] = &a;
  int true_edges = 0, false_edges = 0;
  for (const auto& e : status.edges) {
    const auto a = by_node.find(e.a), b = by_node.find(e.b);
    if (a == by_node.end() || b == by_node.end() || e.weight <= 0) continue;
    (streams[a->second->stream].place == streams[b->second->stream].place ? true_edges
                                                                          : false_edges)++;
  }

  double rss_max = 0, cpu_sum = 0, cpu_max = 0, rss_final = 0;
  int cpu_n = 0;
  {
    std::ofstream csv(o.out_dir + "/timeline.csv");
    csv << "t_s,keyframes_sent,keyframes_decided,shed_queries,pending_queries,"
           "decision_ms_recent_p95,mnode_cpu_percent,mnode_rss_mb\n";
    std::lock_guard<std::mutex> lock(rows_mutex);
    for (const TimelineRow& r : rows) {
      csv << Fixed(r.t_s, 1) << "," << r.sent << "," << r.status.matched << "," << r.status.shed
          << "," << r.status.pending << "," << Fixed(r.status.recent_p95, 1) << ","
          << Fixed(r.cpu_percent, 1) << "," << Fixed(r.rss_mb, 1) << "\n";
      rss_max = std::max(rss_max, r.rss_mb);
      if (r.rss_mb > 0) rss_final = r.rss_mb;
      if (r.t_s <= result.replay_s + result.drain_s && o.mnode_pid > 0) {
        cpu_sum += r.cpu_percent;
        cpu_max = std::max(cpu_max, r.cpu_percent);
        ++cpu_n;
      }
    }
  }
  {
    std::ofstream csv(o.out_dir + "/agents.csv");
    csv << "node,stream_node,place,start,keyframes,tx,ty,tz,qx,qy,qz,qw,scale\n";
    for (const auto& a : agents) {
      const auto& T = a.map_from_recorded;
      csv << a.node << "," << streams[a.stream].node << "," << streams[a.stream].place << ","
          << a.start << "," << a.keyframes << "," << T.translation.x() << "," << T.translation.y()
          << "," << T.translation.z() << "," << T.rotation.x() << "," << T.rotation.y() << ","
          << T.rotation.z() << "," << T.rotation.w() << "," << T.scale << "\n";
    }
  }
  {
    std::ofstream csv(o.out_dir + "/merges.csv");
    csv << "t_s,node_a,node_b,same_place,rotation_deg,translation_cm,scale_error,wrong,why\n";
    for (const auto& m : score.merges)
      csv << Fixed(m.t_s, 2) << "," << m.a << "," << m.b << "," << (m.same_place ? 1 : 0) << ","
          << (m.scored ? Fixed(m.rotation_deg, 3) : "") << ","
          << (m.scored ? Fixed(m.translation_m * 100, 3) : "") << ","
          << (m.scored ? Fixed(m.scale_error, 4) : "") << "," << (m.wrong ? 1 : 0) << ",\"" << m.why
          << "\"\n";
  }
  double worst_rot = 0, worst_cm = 0;
  for (const auto& m : score.merges)
    if (m.scored && !m.wrong) {
      worst_rot = std::max(worst_rot, m.rotation_deg);
      worst_cm = std::max(worst_cm, m.translation_m * 100);
    }
  const uint64_t per_agent = agents.empty() ? 0 : result.keyframes_sent / agents.size();
  const bool kept_up = result.drained && status.shed == 0;
  std::ostringstream j;
  j << "{\n"
    << "  \"agents\": " << agents.size() << ",\n"
    << "  \"streams\": " << streams.size() << ",\n"
    << "  \"keyframes\": " << result.keyframes_sent << ",\n"
    << "  \"keyframes_per_agent\": " << per_agent << ",\n"
    << "  \"keyframes_dropped_by_links\": " << result.keyframes_dropped << ",\n"
    << "  \"rate_kf_per_s_per_agent\": "
    << Fixed(
           o.rate_kf_s > 0 ? o.rate_kf_s : (result.replay_s > 0 ? per_agent / result.replay_s : 0),
           3)
    << ",\n"
    << "  \"replay_s\": " << Fixed(result.replay_s, 1) << ",\n"
    << "  \"replay_schedule_lag_max_ms\": " << Fixed(lag_max_s * 1000, 1) << ",\n"
    << "  \"drain_s\": " << Fixed(result.drain_s, 1) << ",\n"
    << "  \"drained\": " << (result.drained ? "true" : "false") << ",\n"
    << "  \"kept_up\": " << (kept_up ? "true" : "false") << ",\n"
    << "  \"keyframes_decided\": " << static_cast<uint64_t>(status.matched) << ",\n"
    << "  \"decision_latency_p50_ms\": " << Fixed(status.p50) << ",\n"
    << "  \"decision_latency_p95_ms\": " << Fixed(status.p95) << ",\n"
    << "  \"decision_latency_max_ms\": " << Fixed(status.max) << ",\n"
    << "  \"decision_latency_last200_p95_ms\": " << Fixed(status.recent_p95) << ",\n"
    << "  \"shed_queries\": " << static_cast<uint64_t>(status.shed) << ",\n"
    << "  \"pending_queries_max\": " << static_cast<uint64_t>(status.pending_max) << ",\n"
    << "  \"mnode_rss_mb\": " << Fixed(rss_max, 1) << ",\n"
    << "  \"mnode_rss_mb_final\": " << Fixed(rss_final, 1) << ",\n"
    << "  \"mnode_cpu_percent_mean\": " << Fixed(cpu_n ? cpu_sum / cpu_n : 0, 1) << ",\n"
    << "  \"mnode_cpu_percent_max\": " << Fixed(cpu_max, 1) << ",\n"
    << "  \"overlap_edges_true\": " << true_edges << ",\n"
    << "  \"overlap_edges_false\": " << false_edges << ",\n"
    << "  \"merges\": " << score.merges.size() << ",\n"
    << "  \"merge_commands_received\": " << merges_received.load() << ",\n"
    << "  \"loop_closures\": " << static_cast<uint64_t>(status.loops) << ",\n"
    << "  \"scored\": " << (scored ? "true" : "false") << ",\n"
    << "  \"expected_pairs\": " << score.expected_pairs << ",\n"
    << "  \"merged_pairs\": " << score.merged_pairs << ",\n"
    << "  \"wrong_merges\": " << score.wrong_merges << ",\n"
    << "  \"right_merge_max_rotation_deg\": " << Fixed(worst_rot, 3) << ",\n"
    << "  \"right_merge_max_translation_cm\": " << Fixed(worst_cm, 3) << ",\n"
    << "  \"wrong_merge_definition\": \""
    << common::JsonEscape("agents of different places, or E = G_a (A_a^-1 T A_b) G_b^-1 off by > " +
                          Fixed(o.score.max_rotation_deg, 1) + " deg or > " +
                          Fixed(o.score.max_translation_m * 100, 1) +
                          " cm at the ground-truth centroid of the keyframes behind the merge")
    << "\"\n"
    << "}\n";
  std::ofstream(o.out_dir + "/fleet.json") << j.str();
  DSLAM_LOG(INFO, kModule) << "fleet of " << agents.size() << ": decision p50 " << Fixed(status.p50)
                           << " ms, p95 " << Fixed(status.p95) << " ms, max " << Fixed(status.max)
                           << " ms, " << status.shed << " shed, RSS " << Fixed(rss_max, 1)
                           << " MB; " << score.merged_pairs << "/" << score.expected_pairs
                           << " pairs merged, " << score.wrong_merges << " wrong merges; "
                           << o.out_dir << "/fleet.json";
  return result;
}

}  // namespace dslam::tools
