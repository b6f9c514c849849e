// RANSAC over 3D-3D correspondences for the Sim(3) between two keyframes (or two maps):
// minimal sets of 3 pairs solved by Umeyama, inliers by an error relative to depth,
// refinement on the inliers. Deterministic for a fixed seed.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/geometry/sim3.h"

namespace dslam::common {

struct RansacSim3Options {
  int max_iterations = 500;
  int min_iterations = 20;
  // Stop once this confidence of having drawn an all-inlier sample is reached.
  double confidence = 0.999;
  // Pair i is an inlier when |b_i - T a_i| <= t * |b_i| and |a_i - T^-1 b_i| <= t * |a_i|:
  // monocular depth error grows with distance, so the threshold is relative.
  double relative_threshold = 0.05;
  int min_inliers = 12;
  // Rounds of re-estimation on the inlier set after the sampling stage.
  int refine_rounds = 3;
  // Minimal samples whose triangle is thinner than this (area / longest side^2) are skipped.
  double min_sample_shape = 1e-3;
  bool estimate_scale = true;  // false: SE(3)
  uint32_t seed = 42;

  Status Check() const;
};

struct RansacSim3Result {
  Sim3d b_from_a;
  std::vector<int> inliers;  // indices into the input pairs, increasing
  double rms_relative_error = 0.0;  // over the inliers, |b - T a| / |b|
  int iterations = 0;
};

// Finds b_from_a with points_b[i] ~ b_from_a * points_a[i] for the inlier pairs. Fails when
// there are fewer than 3 pairs or fewer than options.min_inliers inliers.
Result<RansacSim3Result> EstimateSim3Ransac(const std::vector<Eigen::Vector3d>& points_a,
                                            const std::vector<Eigen::Vector3d>& points_b,
                                            const RansacSim3Options& options);

// The inlier test of EstimateSim3Ransac for one model (indices of inlier pairs).
std::vector<int> Sim3Inliers(const Sim3d& b_from_a, const std::vector<Eigen::Vector3d>& points_a,
                             const std::vector<Eigen::Vector3d>& points_b,
                             double relative_threshold);

}  // namespace dslam::common
