// Epipolar line search of one keyframe pixel in another frame (LSD-SLAM style): five
// equally spaced samples along the epipolar line in the keyframe are matched by SSD along
// the epipolar segment in the frame, with sub-pixel refinement; the match becomes an
// inverse depth observation with a variance (geometric + photometric error).
#pragma once

#include <Eigen/Core>

#include "common/camera/pinhole_camera.h"
#include "common/camera/vignette.h"
#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"

namespace dslam::enode {

struct StereoOptions {
  float min_gradient = 6.f;         // |grad I| at the keyframe pixel, grey levels per px
  float min_epl_gradient = 3.f;     // gradient along the epipolar line
  float min_epl_angle_cos = 0.3f;   // |cos| of gradient vs epipolar line
  float min_epipole_distance_px = 5.f;  // pixels this close to the epipole are skipped
  float max_search_px = 100.f;      // longest epipolar segment searched
  float min_search_px = 3.f;        // shortest epipolar segment searched
  float max_ssd = 1300.f;           // best SSD over the 5 samples
  float ambiguity_ratio = 1.5f;     // second best must be this much worse
  float sigma_intensity = 4.f;      // image noise, grey levels
  float sigma_epl_px = 0.5f;        // epipolar line position error (tracking), px
};

enum class StereoStatus { kOk, kSkipped, kOutOfImage, kBadMatch, kAmbiguous };

struct StereoResult {
  StereoStatus status = StereoStatus::kSkipped;
  float inv_depth = 0.f;
  float variance = 0.f;
};

// Pose and brightness of one frame relative to the keyframe, with the epipole terms that
// are the same for all pixels.
class EpipolarStereo {
 public:
  EpipolarStereo(const common::PinholeCamera& camera, const common::ImageLevel& keyframe,
                 const common::ImageLevel& frame, const common::Rigid3d& frame_from_kf,
                 float affine_a, float affine_b, const StereoOptions& options,
                 const common::Vignette* vignette = nullptr);

  // Searches keyframe pixel (x, y) for inverse depths in [d_min, d_max].
  StereoResult Search(int x, int y, float d_min, float d_max) const;

  // Length of the camera baseline relative to the scene (|t| in keyframe units).
  float baseline() const { return baseline_; }

 private:
  float InvDepthAt(const Eigen::Vector3f& ray_rot, float u, float v, bool use_x) const;

  const common::PinholeCamera camera_;
  const common::ImageLevel& kf_;
  const common::ImageLevel& frame_;
  Eigen::Matrix3f R_;
  Eigen::Vector3f t_;
  Eigen::Vector3f centre_in_kf_;  // frame camera centre in keyframe coordinates
  float a_, b_;  // frame -> keyframe brightness, of intensities divided by the vignette
  const common::Vignette* vignette_ = nullptr;  // null or identity: none
  float fx_, fy_, cx_, cy_;
  float baseline_;
  StereoOptions options_;
};

}  // namespace dslam::enode
