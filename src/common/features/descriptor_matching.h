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

// MatchDescriptors(query, train) and MatchDescriptors(train, query) at once, from one
// distance matrix (the L2 and Hamming distances are symmetric): the same matches, in the
// same order, as the two calls, at a quarter of the distance computations (each call
// computes the matrix twice when `mutual` is set).
struct BidirectionalMatches {
  std::vector<FeatureMatch> query_to_train;  // query = query rows, train = train rows
  std::vector<FeatureMatch> train_to_query;  // query = train rows, train = query rows
};
Result<BidirectionalMatches> MatchDescriptorsBothWays(const cv::Mat& query, const cv::Mat& train,
                                                      DescriptorType type,
                                                      const MatchOptions& options);

}  // namespace dslam::common
