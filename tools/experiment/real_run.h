// Experiment III (dslam-experiment real): one mnode and one enode per agent as processes on
// 127.0.0.1, on recorded sequences, scored against ground truth (real_score.h) over --runs
// repetitions. Writes OUT/experiment3.md, OUT/experiment3.json, a top-down PNG per node
// and every run's outputs in OUT/runK/. docs/merge.md, "Experiment III".
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/core/status.h"
#include "common/io/trajectory_io.h"

namespace dslam::tools {

// One enode's input: a recorded sequence, or a frame range of one (enode --first/--last).
struct RealAgent {
  std::string dataset;      // sequence folder
  std::string format;       // kitti | euroc | tum
  std::string calib;        // "" = the layout's (calib.txt, mav0/cam0/sensor.yaml, camera.yaml)
  std::string groundtruth;  // "" = the layout's (see ResolveAgent)
  int first = 0, last = -1;  // frame indices, inclusive; -1 = to the end
};

// "0-59,40-99" -> {{0, 59}, {40, 99}}.
common::Result<std::vector<std::pair<int, int>>> ParseSegments(const std::string& text);
// "DIR[:format[:groundtruth]]"; the format is guessed from the layout when not given.
common::Result<RealAgent> ParseAgentSpec(const std::string& spec);
// kitti (image_0/ + times.txt), euroc (mav0/cam0/data.csv) or tum (rgb.txt).
common::Result<std::string> DetectFormat(const std::string& dir);
// Fills the calibration and ground-truth paths from the layout where empty, and checks that
// they exist. Ground truth: KITTI poses.txt in the folder or ../../poses/NN.txt (the public
// download's layout), EuRoC mav0/state_groundtruth_estimate0/data.csv or
// groundtruth_body.txt, TUM groundtruth.txt.
common::Status ResolveAgent(RealAgent* agent);
// Ground-truth camera poses (EuRoC: body poses times the camera's T_BS from sensor.yaml)
// over the agent's frame range, on the sequence's own clock.
common::Result<common::Trajectory> LoadAgentGroundTruth(const RealAgent& agent);
// Timestamps of every frame of the sequence, in order (what --first/--last index).
common::Result<std::vector<double>> FrameTimes(const RealAgent& agent);

struct RealExperimentOptions {
  std::string bin_dir;  // enode and mnode
  std::string out_dir;
  std::vector<RealAgent> agents;  // node 1, 2, ...
  bool realtime = false;          // enode --realtime: frames at the camera rate
  int runs = 1;
  std::vector<std::string> enode_args, mnode_args;  // extra flags for every enode / the mnode
  double max_dt_s = 0.01;                           // keyframe <-> ground-truth association
};

// 0 when every run was carried out and scored (also without a merge or an initialisation:
// the report says so); 1 on an error of the tool, its inputs or a process.
int RunRealExperiment(const RealExperimentOptions& options);

}  // namespace dslam::tools
