// Pictures of keyframes for a person to judge (the seed's Figure 3): a keyframe's grey image
// next to its semi-dense inverse depth and variance in pseudo colour, and the features
// matched between two keyframes with the RANSAC Sim(3) inliers and outliers told apart.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "common/features/keyframe_match.h"
#include "common/map/map_types.h"

namespace dslam::tools {

// Value range of a pseudo-colour panel: lo maps to the colour map's first colour, hi to its
// last (cv::COLORMAP_JET: blue .. red); pixels without depth are black.
struct PanelRange {
  double lo = 0, hi = 1;
  bool log_scale = false;  // variance spans decades: mapped on log10
};

// The 2nd..98th percentile of the keyframe's valid (inv_depth > 0) values.
PanelRange InverseDepthRange(const common::Keyframe& kf);
PanelRange VarianceRange(const common::Keyframe& kf);

// CV_8UC3; `values` CV_32FC1, black where `inv_depth` <= 0.
cv::Mat PseudoColour(const cv::Mat& values, const cv::Mat& inv_depth, const PanelRange& range);

// image | inverse depth | variance, with a caption line under each (id, ranges, pixel count).
cv::Mat KeyframePanels(const common::Keyframe& kf);

struct PairInspection {
  cv::Mat image;  // a | b, match lines: inliers green, outliers red
  int matches = 0, inliers = 0;
  bool ransac_ok = false;
  std::string ransac_message;  // why RANSAC failed, when it did
  common::Sim3d b_from_a;
};

// Matches a's descriptors to b's (common/features), runs the keyframe Sim(3) RANSAC and draws
// both images side by side. Fails only when the keyframes have no comparable descriptors.
common::Result<PairInspection> InspectPair(const common::Keyframe& a, const common::Keyframe& b,
                                           const common::KeyframeMatchOptions& options = {});

}  // namespace dslam::tools
