// Relative Sim(3) between two keyframes from their features: descriptor matches (ratio
// test) -> 3D-3D RANSAC -> the same in the other direction -> both must agree
// (DESIGN.md: "verify a candidate in both directions before adding it").
#pragma once

#include <vector>

#include "common/core/status.h"
#include "common/features/descriptor_matching.h"
#include "common/features/ransac_sim3.h"
#include "common/map/feature_depth.h"
#include "common/map/map_types.h"

namespace dslam::common {

struct KeyframeMatchOptions {
  MatchOptions match;
  RansacSim3Options ransac;
  // Fewer ratio-test matches than this: no attempt.
  int min_matches = 15;
  // The two directions must agree: |log(b_from_a * a_from_b)| (translation part relative
  // to the scene depth of b) below these bounds.
  double max_rotation_disagreement_deg = 2.0;
  double max_relative_translation_disagreement = 0.05;
  double max_log_scale_disagreement = 0.05;

  Status Check() const;
};

struct KeyframeSim3 {
  Sim3d b_from_a;
  // Inlier feature pairs (feature index in a, feature index in b), from the a->b direction.
  std::vector<std::pair<int, int>> inlier_pairs;
  // The inliers' 3D points in each keyframe (same order as inlier_pairs).
  std::vector<Eigen::Vector3d> inlier_points_a, inlier_points_b;
  double rms_relative_error = 0.0;
  int matches = 0;  // ratio-test matches a->b
};

// One direction: matches a's descriptors to b's, RANSAC on the 3D points. `matches` may be
// given (e.g. from a KeyframeDatabase query, query = a, train = b); empty: computed here.
Result<KeyframeSim3> EstimateKeyframeSim3(const Keyframe& a, const Keyframe& b,
                                          const KeyframeMatchOptions& options,
                                          const std::vector<FeatureMatch>& matches = {});

// Both directions, each with its own matches and RANSAC; fails unless both succeed and
// agree. Returns the a->b estimate refined on the union of both inlier sets.
Result<KeyframeSim3> EstimateKeyframeSim3Bidirectional(const Keyframe& a, const Keyframe& b,
                                                       const KeyframeMatchOptions& options);

// Median depth (z) of the keyframe's feature points, 0 without features.
double MedianFeatureDepth(const Keyframe& kf);



}  // namespace dslam::common
