// The mnode's live status (docs/viewer.md, "mnode status"): what is connected, how many
// keyframes each enode sent, the fusion graph's edges with their weights c_ij, the commands
// issued and the traffic per node. As compact text for a terminal and as JSON for scripts
// (--status-file, rewritten every second by StatusReporter: temp file + rename, so a reader
// never sees half a file).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/core/status.h"
#include "mnode/status/status_screen.h"

namespace dslam::mnode {

struct NodeStatus {
  uint32_t node = 0;
  bool connected = false;
  uint64_t keyframes = 0;       // stored for this node
  uint64_t bytes_received = 0;  // over every connection of this node since the start
  uint64_t messages_received = 0;
  uint64_t shed_queries = 0;  // overlap queries of this node shed (mnode overloaded)
};

struct FusionEdgeStatus {
  uint32_t a = 0, b = 0;  // a < b
  int weight = 0;         // c_ab: matched features summed over keyframe pairs
  bool merged = false;    // a merge between the two maps was ordered
  // Degrees the merge's transform, refitted on the pairs found since, has turned from its
  // decision (-1: no later pair yet, or not a merge decided by this process).
  double moved_deg = -1;
};

struct MnodeStatus {
  double uptime_s = 0;
  std::string listen;
  std::string web;  // the web view's HOST:PORT, "" without --http
  int merge_threshold = 0;
  uint64_t keyframes_matched = 0;
  // Overlap module load (docs/backend.md, "Fleet scale"): keyframe arrival -> decision.
  double decision_ms_p50 = 0, decision_ms_p95 = 0, decision_ms_max = 0;
  double decision_ms_recent_p95 = 0;  // over the last 200 decisions
  uint64_t shed_queries = 0;          // queries shed (keyframes inserted unmatched)
  uint64_t pending_queries = 0, pending_queries_max = 0;
  int merges_issued = 0;
  int loop_closures_issued = 0;
  int inter_map_edges_issued = 0;  // verified pairs between merged maps (both nodes told)
  std::vector<NodeStatus> nodes;       // by node id
  std::vector<FusionEdgeStatus> edges;  // by (a, b)
};

std::string StatusJson(const MnodeStatus& status);
// The fusion graph's edges as a JSON array (status.json and the web view's state).
std::string FusionEdgesJson(const std::vector<FusionEdgeStatus>& edges);
// A few lines, at most ~100 columns, for a terminal.
std::string StatusText(const MnodeStatus& status);
// Writes `path`.tmp and renames it over `path`.
common::Status WriteStatusFile(const MnodeStatus& status, const std::string& path);

struct StatusReporterOptions {
  std::string file;        // "" = no JSON file
  bool terminal = false;   // StatusText on stdout, one block redrawn in place (StatusScreen)
  double period_s = 1.0;
};

// Its own thread: every period, takes a status from `collect` and shows/writes it; once
// more when stopped, so the file ends with the final state.
class StatusReporter {
 public:
  using Collect = std::function<MnodeStatus()>;
  StatusReporter() = default;
  ~StatusReporter() { Stop(); }
  StatusReporter(const StatusReporter&) = delete;
  StatusReporter& operator=(const StatusReporter&) = delete;

  // Checks that the file can be written (first write happens here).
  common::Status Start(StatusReporterOptions options, Collect collect);
  void Stop();

 private:
  void Report();
  void Run();

  StatusReporterOptions options_;
  Collect collect_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;     // guarded by mutex_
  StatusScreen screen_;   // reporter thread only (and Stop after the join)
  int write_failures_ = 0;
};

}  // namespace dslam::mnode
