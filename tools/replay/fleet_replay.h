// The replay itself (dslam-replay): one MnodeLink per agent, the same TCP/protobuf link an
// enode uses (common/net/mnode_link.h: hello, sequenced keyframes and pose graphs,
// acknowledgements), keyframes sent at the recorded pace (times `speed`) or at a fixed
// rate per agent, a pose graph every few keyframes. Meanwhile the mnode's process (CPU,
// RSS from /proc) and its --status-file (decision latency, shed queries, queue depth) are
// sampled once a second. After the last keyframe it waits until the mnode has decided
// (matched or shed) every keyframe, then scores its merges (fleet_score.h) and writes
// OUT/fleet.json, OUT/timeline.csv, OUT/agents.csv and OUT/merges.csv.
#pragma once

#include <string>
#include <vector>

#include "replay/fleet_plan.h"
#include "replay/fleet_score.h"

namespace dslam::tools {

struct ReplayOptions {
  std::string mnode;          // HOST:PORT
  std::string key_file;       // shared key of the mnode ("" = none)
  double speed = 1.0;         // recorded pace x speed
  double rate_kf_s = 0;       // > 0: this many keyframes per second per agent instead
  int pose_graph_every = 10;  // keyframes between pose graphs
  uint64_t seed = 1;          // also the agents' phases
  std::string status_file;    // the mnode's --status-file ("" = no latency figures)
  int mnode_pid = 0;          // sample CPU and RSS of this process (0 = not sampled)
  std::string events_file;    // the mnode's events.jsonl ("" = no scoring)
  std::string out_dir;
  double drain_timeout_s = 300;  // after the last keyframe, for the mnode to decide all
  double settle_s = 3;           // then, for the last merges to be logged
  FleetScoreOptions score;
  common::Status Check() const;
};

struct ReplayResult {
  uint64_t keyframes_sent = 0, keyframes_dropped = 0;
  double replay_s = 0, drain_s = 0;
  bool drained = false;
};

common::Result<ReplayResult> RunReplay(const ReplayOptions& options,
                                       const std::vector<RecordedStream>& streams,
                                       const std::vector<AgentPlan>& agents);

}  // namespace dslam::tools
