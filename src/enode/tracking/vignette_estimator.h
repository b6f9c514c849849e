// Learns the camera's vignetting (common/camera/vignette.h) while tracking (enode
// --vignette; docs/enode.md, "Vignetting"). Each tracked frame's inlier points give the
// log-intensity ratio between their frame pixel and their keyframe pixel against the change
// of (rho^2, rho^4); the frame's mean is taken out (its exposure change); least squares with
// a ridge prior that keeps V at 1 until points have crossed the image. Raw intensities only,
// so the fit does not feed on itself. Forward motion fools it (brightness changes from other
// causes line up with the radius), which is why it is not on by default.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/camera/pinhole_camera.h"
#include "common/camera/vignette.h"

namespace dslam::enode {

struct VignetteEstimatorOptions {
  bool enabled = true;
  // Ridge prior on (v1, v2), in point-equivalents of a unit rho^2 difference.
  double prior = 50.0;
  int point_stride = 4;          // every n-th tracked point feeds the fit
  float min_intensity = 20.f;    // raw grey levels: below and above are not used (log, clipping)
  float max_intensity = 235.f;
  float max_residual_sigmas = 1.5f;  // inliers only (the tracker's normalised residual)
  Eigen::Vector2d max_abs = Eigen::Vector2d(1.5, 1.5);  // a fit beyond this is not applied
  // A fall-off smaller than this at the farthest corner (|v1 + v2|, log brightness) is not
  // applied: a camera without vignetting keeps V = 1 exactly.
  double min_falloff = 0.03;
};

// One frame's evidence: per point the log-intensity ratio and the (rho^2, rho^4)
// differences between its frame pixel and its keyframe pixel.
struct VignetteSample {
  std::vector<double> log_ratio;
  std::vector<Eigen::Vector2d> basis_difference;
};

class VignetteEstimator {
 public:
  VignetteEstimator(const common::PinholeCamera& camera, VignetteEstimatorOptions options);

  // Adds one tracked frame (fewer than 50 points: ignored) and refits.
  void Add(const VignetteSample& sample);
  // What the tracker applies (identity below min_falloff), and the fit itself.
  const common::Vignette& current() const { return current_; }
  const Eigen::Vector2d& estimate() const { return estimate_; }
  // The fit as a vignette, applied or not: what tells a sample's inliers.
  const common::Vignette& fitted() const { return fitted_; }
  const VignetteEstimatorOptions& options() const { return options_; }
  int frames() const { return frames_; }

 private:
  common::PinholeCamera camera_;
  VignetteEstimatorOptions options_;
  Eigen::Matrix2d normal_ = Eigen::Matrix2d::Zero();
  Eigen::Vector2d rhs_ = Eigen::Vector2d::Zero();
  int frames_ = 0;
  Eigen::Vector2d estimate_ = Eigen::Vector2d::Zero();
  common::Vignette fitted_;
  common::Vignette current_;
};

}  // namespace dslam::enode
