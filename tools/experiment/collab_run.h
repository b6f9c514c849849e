// One collaborative run as the experiments need it: render two sequences (cached), start an
// mnode and two enodes as separate processes on 127.0.0.1, wait, and read back the merge
// the mnode decided (events.jsonl) and each node's trajectories.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/geometry/sim3.h"
#include "common/io/trajectory_io.h"

namespace dslam::tools {

struct CollabRunOptions {
  std::string bin_dir;          // where enode, mnode, dslam-render are
  std::string data_dir;         // rendered sequences are cached here
  std::string out_dir;          // this run's outputs
  std::string sequence_a = "S01-A-P20";
  std::string sequence_b = "S01-B-0";
  std::string sequence_c;       // a third enode (node 3) when set
  // A prepared TUM folder (with groundtruth.txt and camera.yaml) node 1 replays instead of
  // the rendered sequence_a (a test's edited replay, e.g. with a covered lens).
  std::string dataset_a;
  int seed = 1;                 // scene seed for dslam-render
  double seconds = 10.0;
  std::vector<std::string> enode_extra_args;  // for both enodes
  std::vector<std::string> mnode_extra_args;
  std::vector<std::vector<std::string>> per_node_args;  // [0] for enode 1, [1] for enode 2
};

struct MergeEvent {
  double t_s = 0;  // since the mnode started
  uint32_t node_a = 0, node_b = 0;
  common::Sim3d map_a_from_map_b;
  std::vector<double> timestamps_a, timestamps_b;  // keyframes behind the merge
  int keyframe_pairs = 0, inlier_points = 0;       // the evidence the mnode merged on
};

// One enode process of a run: its flags after `enode --node-id N --mnode ADDR` (dataset,
// format, calibration, --out, ...).
struct EnodeLaunch {
  std::vector<std::string> args;
  std::string log;  // its stdout/stderr
};

// Starts an mnode on a free 127.0.0.1 port (--out mnode_out, plus mnode_args), then the
// enodes as nodes 1..N; waits for every enode, then stops the mnode. Exit codes in order.
struct ProcessRun {
  int exit_mnode = 0;
  std::vector<int> exit_enodes;
};
common::Result<ProcessRun> RunMnodeAndEnodes(const std::string& bin_dir, const std::string& mnode_out,
                                             const std::vector<std::string>& mnode_args,
                                             const std::vector<EnodeLaunch>& enodes,
                                             const std::string& mnode_log);

struct CollabRunResult {
  int exit_mnode = 0, exit_a = 0, exit_b = 0, exit_c = 0;
  std::optional<MergeEvent> merge;  // the first one
  std::string gt_a, gt_b, gt_c;     // ground-truth files (gt_c/out_c: with a third node)
  std::string out_a, out_b, out_c;  // enode output folders
  std::string events;               // the mnode's events.jsonl
};

common::Result<CollabRunResult> RunCollaborative(const CollabRunOptions& options);

// A run scored against ground truth (DESIGN.md, "How to score a merge"); the centroid is
// that of the keyframes behind the merge (all ground truth when the event lists none).
struct RunScore {
  bool merged = false;
  double merge_time_s = 0;  // since the mnode started
  double translation_m = 0, rotation_deg = 0, scale_error = 0;  // the decision's transform
  // The same at the end of the run, the merge as each node's joined map holds it (its
  // peer_keyframes.tum against the peer's own keyframes): the worse of the two nodes.
  bool final_scored = false;
  double final_translation_m = 0, final_rotation_deg = 0;
  double own_ate_a = -1, own_ate_b = -1;        // each node's own keyframes, Sim(3)-aligned
  double merged_ate_a = -1, merged_ate_b = -1;  // keyframes.tum (own + peer) vs both GTs
  double combined_length_m = 0;
};
common::Result<RunScore> ScoreRun(const CollabRunResult& run, double max_dt_s = 0.01);

// Ground-truth positions nearest each timestamp (those within max_dt_s).
std::vector<Eigen::Vector3d> PositionsAt(const common::Trajectory& gt, const std::vector<double>& times,
                                         double max_dt_s = 0.05);

// Length of a trajectory's path (sum of the steps between consecutive poses), metres.
double PathLength(const common::Trajectory& t);
// Both nodes' ground truth in one trajectory (each sequence has its own clock offset), as
// their merged keyframes.tum are scored.
common::Result<common::Trajectory> CombinedGroundTruth(const CollabRunResult& run);

// Reads the first merge event of an events.jsonl file.
common::Result<std::optional<MergeEvent>> ReadMergeEvent(const std::string& events_path);
// Every merge event, in order.
common::Result<std::vector<MergeEvent>> ReadMergeEvents(const std::string& events_path);

// The number after "key": in one line of our own JSON output (events.jsonl, stats.json,
// status.json), searched from `from`.
std::optional<double> JsonNumber(const std::string& line, const std::string& key, size_t from = 0);

}  // namespace dslam::tools
