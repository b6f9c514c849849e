// Descriptor matching between two feature sets (brute force, Lowe's ratio test), for
// keyframe pairs and frame-to-keyframe matching. Many-keyframe search: keyframe_database.h.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::common {

struct FeatureMatch {
  int query = 0;  // row in the query descriptors
  int train = 0;  // row in the train descriptors
  float distance = 0.f;  // L2 (SIFT) or Hamming (ORB)
};

struct MatchOptions {
  // Lowe's ratio: best distance < ratio * second best (on distances, not squared).
  double ratio = 0.8;
  // Keep a match only when it is also the best match in the other direction.
  bool mutual = true;
  // Matches with a distance above this are dropped (<= 0: no limit). SIFT descriptors from
  // OpenCV have norm ~512; ORB distances range 0..256.
  double max_distance = 0.0;

  Status Check() const;
};

// cv::NORM_L2 for SIFT, cv::NORM_HAMMING for ORB.
int NormForDescriptorType(DescriptorType type);

// Matches every query row to the train rows. Returns an error for mismatched types/sizes.
Result<std::vector<FeatureMatch>> MatchDescriptors(const cv::Mat& query, const cv::Mat& train,
                                                   DescriptorType type,
                                                   const MatchOptions& options);

}  // namespace dslam::common
