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
  int seed = 1;                 // scene seed for dslam-render
  double seconds = 10.0;
  std::vector<std::string> enode_extra_args;
};

struct MergeEvent {
  uint32_t node_a = 0, node_b = 0;
  common::Sim3d map_a_from_map_b;
  std::vector<double> timestamps_a, timestamps_b;  // keyframes behind the merge
};

struct CollabRunResult {
  int exit_mnode = 0, exit_a = 0, exit_b = 0;
  std::optional<MergeEvent> merge;
  std::string gt_a, gt_b;  // ground-truth files
  std::string out_a, out_b;  // enode output folders
};

common::Result<CollabRunResult> RunCollaborative(const CollabRunOptions& options);

// Reads the first merge event of an events.jsonl file.
common::Result<std::optional<MergeEvent>> ReadMergeEvent(const std::string& events_path);

}  // namespace dslam::tools
