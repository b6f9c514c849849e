#include "enode/tracking/vignette_estimator.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace dslam::enode {

VignetteEstimator::VignetteEstimator(const common::PinholeCamera& camera,
                                     VignetteEstimatorOptions options)
    : camera_(camera), options_(options) {}

void VignetteEstimator::Add(const VignetteSample& sample) {
  const size_t n = sample.log_ratio.size();
  if (!options_.enabled || n < 50 || sample.basis_difference.size() != n) return;
  // The frame's exposure change is its mean log ratio: centre both sides.
  double mean_y = 0.0;
  Eigen::Vector2d mean_x = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    mean_y += sample.log_ratio[i];
    mean_x += sample.basis_difference[i];
  }
  mean_y /= static_cast<double>(n);
  mean_x /= static_cast<double>(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d x = sample.basis_difference[i] - mean_x;
    normal_.noalias() += x * x.transpose();
    rhs_.noalias() += x * (sample.log_ratio[i] - mean_y);
  }
  ++frames_;
  const Eigen::Vector2d v =
      (normal_ + options_.prior * Eigen::Matrix2d::Identity()).ldlt().solve(rhs_);
  if (!v.allFinite() || (v.cwiseAbs().array() > options_.max_abs.array()).any()) return;
  estimate_ = v;
  fitted_ = common::Vignette(camera_, v(0), v(1));
  current_ = std::abs(v(0) + v(1)) >= options_.min_falloff ? common::Vignette(camera_, v(0), v(1))
                                                             : common::Vignette();
}

}  // namespace dslam::enode
