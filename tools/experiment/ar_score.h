// Where a peer draws a node's virtual object, against ground truth (issue: "a cube placed by
// node 1 is drawn by node 2 at the pixel that ground truth predicts"). The object was placed
// by an AR script at pixel (u, v) of the placing node's first keyframe `time_s` after its
// first one; ground truth puts it where that pixel's ray meets the rendered scene (depth
// from the renderer at the keyframe's true pose). Each frame of the viewing node's headless
// AR output (objects.csv) that draws the object is compared with the projection of that
// point through the viewer's true pose at the frame's time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::tools {

struct ArPlacement {
  std::string own_keyframes;  // the placing node's own_keyframes.tum
  std::string groundtruth;    // its sequence's groundtruth.txt
  uint32_t owner = 0;         // its node id
  double time_s = 0.0;        // the script's time and pixel
  double u = 0.0, v = 0.0;
};

struct ArPixelScore {
  int frames = 0;  // viewer frames that drew the object
  double median_px = 0, p90_px = 0, max_px = 0;
  std::vector<double> errors_px;
};

// `objects_csv` / `viewer_groundtruth`: the viewing node's AR output and true trajectory.
// `seed`: the rendered scene's seed.
common::Result<ArPixelScore> ScoreArObject(const ArPlacement& placement, const std::string& objects_csv,
                                           const std::string& viewer_groundtruth, uint32_t seed = 1);

}  // namespace dslam::tools
