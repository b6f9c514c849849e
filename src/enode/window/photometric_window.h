// Windowed photometric bundle adjustment (docs/enode.md, "Local window"): the poses and
// affine brightness of the last few keyframes and the inverse depths of well-spread points
// hosted in them, optimised jointly on the photometric error of a small pixel pattern in
// every other keyframe of the window that sees the point. Robust (Huber) weights; each
// point's inverse depth keeps the depth filter's estimate as a prior, which also fixes the
// scale. The oldest keyframe of the window is fixed (pose and brightness): keyframes leave
// the window by being fixed, not marginalised (docs/enode.md says why).
//
// Plain data in and out; Ceres stays inside photometric_window.cc.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "common/camera/pinhole_camera.h"
#include "common/camera/vignette.h"
#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"

namespace dslam::enode {

struct WindowOptions {
  int max_iterations = 6;
  float sigma_intensity = 4.f;  // image noise, grey levels
  // Huber threshold on one pixel's normalised residual; a point's pattern is one residual
  // block, so the block threshold is this times sqrt(pattern size).
  float huber_k = 2.f;
  // Priors keeping each keyframe's affine brightness a * I + b (a = exp(log_a)) near
  // identity: standard deviations of log a and of b (grey levels).
  double affine_sigma_log_a = 0.1;
  double affine_sigma_b = 10.0;
  // Points per host keyframe, one per grid cell (the highest gradient among pixels with
  // depth); pixels whose inverse-depth standard deviation exceeds this fraction of the
  // inverse depth are not used.
  int points_per_keyframe = 300;
  float max_relative_sigma = 0.5f;
  // A point is observed in a target when its pattern projects at least this far inside.
  float border_px = 3.f;
  // Each point's prior is the depth filter's estimate with its variance times this. The
  // filter's variance counts each frame's observation as independent, but a rotation error
  // shared by the frames of a turn biases them all alike: held to that variance (1) the
  // window hardly moves the depth; 100, with MappingStageOptions::window_depth_field carrying
  // the change to the rest of the map, lets it correct the bias (docs/enode.md, "Local window").
  double prior_variance_scale = 100.0;
  // A point is observed only in keyframes at most this many window positions from its host
  // (0: in all). 1 on KITTI 07 0-99: frames.tum 0.69 -> 0.53 %, but fast pans (S01-A-PAN)
  // 0.051 -> 0.124 %: revisits lose their constraints (docs/enode.md, "Local window").
  int max_target_gap = 0;
  // A frame that only observes (hosts no points: the window's new frame) sees only the
  // points of the keyframes at most this many positions before it (1: the current keyframe,
  // what tracking aligned it to; 0: all). The frame's refined pose is what the next
  // keyframe's depth is propagated with; older keyframes' points seen across a long baseline
  // pulled it (KITTI 07 0-99: 0.69 -> 0.61 %, highway 0.56 -> 0.50 %, fast pans unchanged;
  // docs/enode.md, "Local window").
  int frame_max_gap = 1;
  bool Check() const {
    return max_iterations > 0 && sigma_intensity > 0 && huber_k > 0 && affine_sigma_log_a > 0 &&
           affine_sigma_b > 0 && points_per_keyframe > 0 && max_relative_sigma > 0 &&
           prior_variance_scale > 0 && max_target_gap >= 0 && frame_max_gap >= 0;
  }
};

// A point hosted in a keyframe: its pixel, inverse depth (host units) and variance. The
// solve writes refined_* (refined = false when the point had no observation).
struct WindowPoint {
  int x = 0, y = 0;
  double inv_depth = 0.0;
  double variance = 0.0;
  double refined_inv_depth = 0.0;
  double refined_variance = 0.0;
  int observations = 0;
  bool refined = false;
};

struct WindowKeyframe {
  std::shared_ptr<const common::ImagePyramid> pyramid;  // level 0 is used
  // Pose in the window's frame; `scale` converts this keyframe's depth units into the
  // window's (the Sim(3) scale of the keyframe), and stays fixed.
  common::Rigid3d world_from_kf;
  double scale = 1.0;
  double log_a = 0.0, b = 0.0;  // brightness: a * I + b maps onto a common reference
  bool fixed = false;           // pose and brightness held constant
  std::vector<WindowPoint> points;  // hosted points (none for a frame that only observes)
  // Written by the solve for a free keyframe: the marginal covariance of its pose over
  // (dv, dw) of the update t <- t + dv, R <- Exp(dw) R in the window's frame (points and
  // the other keyframes eliminated).
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  bool has_covariance = false;
};

// Information (6x6, over (v, w) of a right perturbation of kf_from_other, the pose graph's
// convention) of the relative pose between a fixed keyframe `anchor` and a free keyframe
// `other` of the same solve, from other's marginal covariance.
Eigen::Matrix<double, 6, 6> RelativePoseInformation(const WindowKeyframe& anchor,
                                                    const WindowKeyframe& other);

struct WindowSummary {
  int keyframes = 0, points = 0, residual_blocks = 0, iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  double solve_ms = 0.0;
  // Median |residual| over the pattern pixels, in units of sigma_intensity, before and after.
  double initial_median_residual = 0.0, final_median_residual = 0.0;
  bool converged = false;
};

// Points of a host keyframe from its level-0 inverse depth and variance (0 = no depth):
// one per cell of a grid sized for options.points_per_keyframe, the pixel with the highest
// gradient among those with confident depth.
std::vector<WindowPoint> SelectWindowPoints(const common::ImagePyramid& pyramid,
                                            const std::vector<float>& inv_depth,
                                            const std::vector<float>& variance,
                                            const WindowOptions& options);

// Optimises the non-fixed keyframes' poses and brightness and all points' inverse depths in
// place. At least one keyframe must be fixed. Deterministic (one thread).
// Intensities are divided by `vignette` (null: none) at their pixels.
WindowSummary OptimiseWindow(const common::PinholeCamera& camera,
                             std::vector<WindowKeyframe>* keyframes, const WindowOptions& options,
                             const common::Vignette* vignette = nullptr);

}  // namespace dslam::enode
