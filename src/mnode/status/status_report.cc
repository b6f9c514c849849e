#include "mnode/status/status_report.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "common/core/logging.h"
#include "mnode/commands/event_log.h"

namespace dslam::mnode {
namespace {
constexpr const char* kModule = "status";

std::string Bytes(uint64_t b) {
  char buf[32];
  if (b >= (1u << 20))
    std::snprintf(buf, sizeof(buf), "%.1f MB", static_cast<double>(b) / (1 << 20));
  else if (b >= 1024)
    std::snprintf(buf, sizeof(buf), "%.1f kB", static_cast<double>(b) / 1024);
  else
    std::snprintf(buf, sizeof(buf), "%llu B", static_cast<unsigned long long>(b));
  return buf;
}
// One write() where the terminal allows it: a log line from another thread cannot land in
// the middle of an escape sequence.
void WriteAll(const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(STDOUT_FILENO, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += static_cast<size_t>(n);
  }
}
}  // namespace

static std::string FormatDeg(double deg) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.2f deg", deg);
  return text;
}

std::string FusionEdgesJson(const std::vector<FusionEdgeStatus>& edges) {
  std::string out = "[";
  for (const FusionEdgeStatus& e : edges) {
    if (out.size() > 1) out += ", ";
    JsonObject edge;
    edge.Add("a", e.a).Add("b", e.b).Add("weight", e.weight).AddRaw("merged", e.merged ? "true" : "false");
    if (e.moved_deg >= 0) edge.Add("moved_deg", e.moved_deg);
    out += edge.str();
  }
  return out + "]";
}

std::string StatusJson(const MnodeStatus& s) {
  std::string nodes = "[";
  for (const NodeStatus& n : s.nodes) {
    if (nodes.size() > 1) nodes += ", ";
    nodes += JsonObject()
                 .Add("node", n.node)
                 .AddRaw("connected", n.connected ? "true" : "false")
                 .Add("keyframes", static_cast<int64_t>(n.keyframes))
                 .Add("bytes_received", static_cast<int64_t>(n.bytes_received))
                 .Add("messages_received", static_cast<int64_t>(n.messages_received))
                 .Add("shed_queries", static_cast<int64_t>(n.shed_queries))
                 .str();
  }
  nodes += "]";
  const std::string edges = FusionEdgesJson(s.edges);
  return JsonObject()
             .Add("uptime_s", s.uptime_s)
             .Add("listen", s.listen)
             .Add("web", s.web)
             .Add("merge_threshold", s.merge_threshold)
             .Add("keyframes_matched", static_cast<int64_t>(s.keyframes_matched))
             .Add("decision_ms_p50", s.decision_ms_p50)
             .Add("decision_ms_p95", s.decision_ms_p95)
             .Add("decision_ms_max", s.decision_ms_max)
             .Add("decision_ms_recent_p95", s.decision_ms_recent_p95)
             .Add("shed_queries", static_cast<int64_t>(s.shed_queries))
             .Add("pending_queries", static_cast<int64_t>(s.pending_queries))
             .Add("pending_queries_max", static_cast<int64_t>(s.pending_queries_max))
             .Add("merges_issued", s.merges_issued)
             .Add("loop_closures_issued", s.loop_closures_issued)
             .Add("inter_map_edges_issued", s.inter_map_edges_issued)
             .AddRaw("nodes", nodes)
             .AddRaw("fusion_edges", edges)
             .str() +
         "\n";
}

std::string StatusText(const MnodeStatus& s) {
  std::ostringstream out;
  char head[160];
  std::snprintf(head, sizeof(head),
                "mnode %s  up %.0f s  | %llu keyframes matched | merges %d (+%d edges) | loop closures %d\n",
                s.listen.c_str(), s.uptime_s, static_cast<unsigned long long>(s.keyframes_matched),
                s.merges_issued, s.inter_map_edges_issued, s.loop_closures_issued);
  out << head;
  if (s.shed_queries > 0 || s.pending_queries > 0) {
    char load[160];
    std::snprintf(load, sizeof(load),
                  "  overload: %llu queries pending, %llu shed (decision p95 %.0f ms)\n",
                  static_cast<unsigned long long>(s.pending_queries),
                  static_cast<unsigned long long>(s.shed_queries), s.decision_ms_recent_p95);
    out << load;
  }
  if (!s.web.empty()) out << "  web view http://" << s.web << "/\n";
  if (s.nodes.empty()) out << "  no enode yet\n";
  for (const NodeStatus& n : s.nodes) {
    char line[160];
    std::snprintf(line, sizeof(line), "  enode %-5u %-8s %6llu keyframes  %10s received\n", n.node,
                  n.connected ? "online" : "offline", static_cast<unsigned long long>(n.keyframes),
                  Bytes(n.bytes_received).c_str());
    out << line;
  }
  if (!s.edges.empty()) {
    out << "  fusion graph (merge at c > " << s.merge_threshold << "):";
    for (const FusionEdgeStatus& e : s.edges)
      out << "  " << e.a << "-" << e.b << " c=" << e.weight << (e.merged ? " merged" : "")
          << (e.moved_deg >= 0 ? " (moved " + FormatDeg(e.moved_deg) + ")" : "");
    out << "\n";
  }
  return out.str();
}

common::Status WriteStatusFile(const MnodeStatus& status, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return common::Status::Error("cannot write " + tmp);
    out << StatusJson(status);
    out.flush();
    if (!out) return common::Status::Error("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return common::Status::Error("cannot rename " + tmp + " to " + path + ": " + ec.message());
  return common::Status::Ok();
}

common::Status StatusReporter::Start(StatusReporterOptions options, Collect collect) {
  CHECK(!thread_.joinable()) << "StatusReporter started twice";
  if (options.period_s <= 0) return common::Status::Error("status period must be > 0");
  options_ = std::move(options);
  collect_ = std::move(collect);
  if (!options_.file.empty())
    DSLAM_RETURN_IF_ERROR(WriteStatusFile(collect_(), options_.file).WithContext("--status-file"));
  if (options_.file.empty() && !options_.terminal) return common::Status::Ok();
  stop_ = false;
  thread_ = std::thread([this] { Run(); });
  return common::Status::Ok();
}

void StatusReporter::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  if (options_.terminal) WriteAll(screen_.Finish());
}

void StatusReporter::Report() {
  const MnodeStatus status = collect_();
  if (!options_.file.empty()) {
    const common::Status written = WriteStatusFile(status, options_.file);
    if (!written.ok() && write_failures_++ == 0)
      DSLAM_LOG(WARNING, kModule) << written.message() << " (further failures not logged)";
  }
  if (options_.terminal) {
    const std::string text = StatusText(status);
    winsize size{};
    std::string frame;
    if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_row > 4 && size.ws_col > 10) {
      frame = screen_.Draw(text, size.ws_row, size.ws_col);
    } else {  // not a terminal after all: each status below the last
      frame = text;
    }
    WriteAll(frame);
  }
}

void StatusReporter::Run() {
  const auto period = std::chrono::duration<double>(options_.period_s);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    cv_.wait_for(lock, period, [this] { return stop_; });
    lock.unlock();
    Report();
    lock.lock();
  }
}

}  // namespace dslam::mnode
