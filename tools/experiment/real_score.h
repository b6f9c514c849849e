// Scoring of Experiment III (dslam-experiment real): collaborative runs on recorded
// sequences. Agents are either segments of one sequence (one clock, one ground truth) or
// separate sequences in one ground-truth frame. Pure functions over trajectories, so that
// they can be tested against hand-computed transforms; the runner is real_run.h.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/eval/trajectory_eval.h"
#include "common/io/trajectory_io.h"
#include "experiment/collab_run.h"

namespace dslam::tools {

// One enode of a run as the scores see it.
struct AgentTrajectories {
  common::Trajectory gt;      // ground-truth camera poses of the frames it replayed
  common::Trajectory own;     // own_keyframes.tum
  common::Trajectory merged;  // keyframes.tum: own keyframes + the peers' it received
  // Agents with the same source replay parts of one sequence (same clock): their ground
  // truths are pieces of one path.
  std::string source;
};

// Length of the path all agents covered together: per source, the union of its agents'
// ground-truth poses (by timestamp) in time order; summed over sources. Two segments of a
// sequence that overlap count the shared part once; a gap between disjoint segments of one
// sequence counts as the straight step across it.
double JointPathLength(const std::vector<AgentTrajectories>& agents);

// The entries of `merged` that are not in `own` (same timestamp and position): the peers'
// keyframes. Each own entry removes at most one merged entry.
common::Trajectory PeerKeyframes(const common::Trajectory& merged, const common::Trajectory& own);

// The node's merged keyframes against ground truth, one Sim(3) alignment for all of them:
// own keyframes are associated with the node's own ground truth, each peer keyframe with
// the ground truth of the other agent that has a pose nearest its timestamp (within
// max_dt_s). So segments of one sequence with keyframes at the same instant are all scored.
struct MergedAte {
  common::AteResult ate;
  int own = 0, peers = 0;  // keyframes associated
  std::vector<common::PosePair> own_pairs, peer_pairs;  // aligned (for the plot)
};
common::Result<MergedAte> ComputeMergedAte(const std::vector<AgentTrajectories>& agents, size_t node,
                                           double max_dt_s);

// One merge the mnode ordered, scored with the definition of DESIGN.md ("How to score a
// merge"): G_i aligns node i's own keyframes to ground truth; E = G_a * T_ab * G_b^-1.
struct MergeScore {
  uint32_t node_a = 0, node_b = 0;
  double time_s = 0;
  int keyframe_pairs = 0, inlier_points = 0;
  double translation_m = 0, translation_pct = 0;  // |E(c) - c|; % of the joint path
  double rotation_deg = 0;
  double scale_pct = 0;  // 100 |s(E) - 1|
};
// Agents are nodes 1..N in order. The centroid c is that of the ground-truth positions of
// the keyframes behind the merge (all of both agents' ground truth when the event has none).
common::Result<MergeScore> ScoreMergeEvent(const std::vector<AgentTrajectories>& agents,
                                           const MergeEvent& merge, double joint_path_m,
                                           double max_dt_s);

// Median and range of repeated measurements (collaborative runs are not deterministic).
struct Spread {
  int n = 0;
  double median = 0, min = 0, max = 0;
};
Spread SpreadOf(std::vector<double> values);

}  // namespace dslam::tools
