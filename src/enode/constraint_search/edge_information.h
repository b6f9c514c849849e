// Information matrix of a Sim(3) edge estimated from 3D-3D inliers.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/geometry/sim3.h"

namespace dslam::enode {

// For b_from_a estimated from inlier pairs (a_i, b_i): the Gauss-Newton information
//   H = scale * sum_i J_i^T J_i / sigma_i^2,   J_i = d(b_from_a * exp(delta) * a_i) / d delta,
// over the tangent (v, w, sigma) of a right perturbation (the convention of the pose-graph
// residual log(measured^-1 * pose_i^-1 * pose_j)), with point noise sigma_i = k * |b_i|,
// k = max(rms_relative_error, min_relative_sigma). `scale` < 1 accounts for correlated
// feature errors. A tiny ridge keeps H positive definite.
common::Matrix7d InformationFromInliers(const common::Sim3d& b_from_a,
                                        const std::vector<Eigen::Vector3d>& inliers_a,
                                        const std::vector<Eigen::Vector3d>& inliers_b,
                                        double rms_relative_error, double min_relative_sigma,
                                        double scale);

}  // namespace dslam::enode
