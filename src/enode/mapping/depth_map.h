// Semi-dense inverse depth of one keyframe with per-pixel variance and validity, refined by
// epipolar stereo against tracked frames (probabilistic fusion of Gaussians), regularised,
// pruned, and propagated into the next keyframe. Owned and written by the mapping thread
// only.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"
#include "enode/mapping/epipolar_stereo.h"

namespace dslam::enode {

struct DepthMapOptions {
  StereoOptions stereo;
  float max_inv_depth = 8.f;     // new hypotheses: search (0, max] (mean is normalised to 1)
  float min_inv_depth = 0.02f;
  float min_relative_baseline = 0.01f;  // |t| * mean inverse depth below this: no stereo
  float outlier_sigmas = 2.5f;   // observation vs prior inconsistency test
  float prediction_var_growth = 1.01f;  // prior variance inflation per observation
  int validity_initial = 5;
  int validity_max = 20;
  int regularise_radius = 2;
  // true: the regularised value replaces the filter's estimate (LSD-SLAM style); false: it
  // is only what tracking and export see. In-place measured better on KITTI and S01-B.
  bool regularise_in_place = true;
  int min_neighbours = 3;        // fewer compatible neighbours: isolated, removed
  float propagation_noise = 0.01f;  // relative (d'^2 * noise^2) added when propagating
  float max_propagation_intensity_diff = 40.f;
  float max_initial_variance = 0.5f;  // new hypotheses with more variance are not created
  // A pixel at validity_max (long consistent) is searched in one of this many frames, the
  // pixels taking turns in a checkerboard (1: every frame). Such a pixel's estimate changes
  // little from one frame to the next, and the searches of pixels with depth are most of the
  // filter's time (docs/enode.md, "Where the time goes").
  int converged_stride = 2;
};

struct DepthPixel {
  float inv_depth = 0.f;  // the filter's estimate
  float smoothed = 0.f;   // regularised estimate (what tracking and export see)
  float variance = 0.f;
  int validity = 0;
  bool valid = false;
};

struct ObserveStats {
  int updated = 0, created = 0, failed = 0, skipped = 0;
};

class DepthMap {
 public:
  DepthMap(const common::PinholeCamera& camera,
           std::shared_ptr<const common::ImagePyramid> pyramid, DepthMapOptions options);

  int width() const { return width_; }
  int height() const { return height_; }
  const DepthPixel& at(int x, int y) const { return pixels_[static_cast<size_t>(y) * width_ + x]; }
  const common::PinholeCamera& camera() const { return camera_; }
  const std::shared_ptr<const common::ImagePyramid>& pyramid() const { return pyramid_; }

  void SetHypothesis(int x, int y, float inv_depth, float variance, int validity);

  // Stereo update from a frame with pose frame_from_kf and brightness (a, b) mapping frame
  // intensities onto keyframe ones. With create = true, pixels without depth are searched
  // along their whole epipolar line.
  ObserveStats Observe(const common::ImagePyramid& frame, const common::Rigid3d& frame_from_kf,
                       float affine_a, float affine_b, bool create,
                       const common::Vignette* vignette = nullptr);

  // Smooths each depth with its compatible neighbours into `smoothed` (and into the
  // filter's estimate when regularise_in_place) and removes isolated points.
  void Regularise();

  // The depth of this keyframe seen from `new_from_this` (a new keyframe at that pose, with
  // its own image pyramid): transformed points, variance growth, collisions and occlusion
  // checks.
  std::unique_ptr<DepthMap> Propagate(const common::Rigid3d& new_from_this,
                                      std::shared_ptr<const common::ImagePyramid> new_pyramid) const;

  int NumValid() const;
  float MeanInvDepth() const;
  // d *= factor, v *= factor^2 (changes the keyframe's scale).
  void ScaleInvDepth(float factor);
  // Each pixel with depth: its inverse depth, smoothed value and variance (squared) times
  // factor(x, y, inverse depth).
  void ScaleInvDepth(const std::function<float(int, int, float)>& factor);

  // Dense level-0 arrays (0 = no depth), for tracking and export.
  void Export(std::vector<float>* inv_depth, std::vector<float>* variance) const;

 private:
  // Observe's candidates are split into at most this many chunks run in parallel.
  static constexpr int kObserveChunks = 16;
  // One candidate pixel's stereo search and filter update (writes pixels_[i] only).
  void ObservePixel(int i, const EpipolarStereo& stereo, float n2, float mean_id, bool create,
                    int turn, ObserveStats* stats);
  // Regularise's smoothing of rows [y0, y1): smoothed[i] and keep[i] of every pixel there,
  // from packed inverse depths (0 = none), variances and weights (1 / variance).
  void RegulariseRows(int y0, int y1, const float* depth, const float* variance,
                      const float* weight, float* smoothed, char* keep) const;

  common::PinholeCamera camera_;
  std::shared_ptr<const common::ImagePyramid> pyramid_;
  DepthMapOptions options_;
  int width_, height_;
  std::vector<DepthPixel> pixels_;
  std::vector<int> candidates_;  // pixel indices with enough gradient for stereo
  int observed_frames_ = 0;      // frames searched so far (whose turn it is, converged_stride)
};

}  // namespace dslam::enode
