// PNG figures for the experiment reports.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"

namespace dslam::tools {

struct TrialErrors {
  int trial = 0;
  bool merged = false;
  double translation_cm = 0, rotation_deg = 0;  // when merged and scored
  bool scored = false;
};

// Experiment I: one bar per trial for the translation error (top) and the rotation error
// (bottom), each with the bar to meet drawn across; trials without a merge are marked.
common::Status PlotTrialErrors(const std::vector<TrialErrors>& trials, double bar_cm, double bar_deg,
                               const std::string& title, const std::string& png_path);

// The overlap recall benchmark (dslam-experiment recall): a grid of recall per viewpoint
// angle (rows) and distance ratio (columns), each cell coloured from red (0) to green (1)
// and labelled with its recall and pair count, and bars of recall per roll bin.
struct RecallFigure {
  std::string title;
  std::vector<std::string> row_labels, column_labels;
  std::vector<std::vector<int>> detected, pairs;  // [row][column]
  std::vector<std::string> roll_labels;
  std::vector<int> roll_detected, roll_pairs;
};
common::Status PlotRecall(const RecallFigure& figure, const std::string& png_path);

// Experiment III: one node's map from above (the ground truth's principal plane): every
// agent's ground-truth path (grey), the node's own keyframes (blue) and the peers'
// keyframes it holds after the merge (orange), Sim(3)-aligned to ground truth.
struct MapFigure {
  std::string title;
  std::vector<std::vector<Eigen::Vector3d>> ground_truth;  // one path per agent
  std::vector<Eigen::Vector3d> own, peers;
};
common::Status PlotMapFromAbove(const MapFigure& figure, const std::string& png_path, int size_px = 800);

}  // namespace dslam::tools
