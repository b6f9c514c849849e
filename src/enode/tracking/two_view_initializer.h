// Two-view start of a monocular map (docs/enode.md, "Initialisation"): corners of a
// reference frame are tracked frame to frame with pyramidal optical flow until their
// parallax is large enough; then the essential matrix (RANSAC), recoverPose and
// triangulation give the second view's pose (unit baseline) and depth seeds. Without
// parallax it never succeeds: the caller refuses to start.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"

namespace dslam::enode {

struct InitializerOptions {
  int max_corners = 1500;
  double corner_quality = 0.005;
  double corner_min_distance_px = 8.0;
  double min_median_flow_px = 6.0;    // below: do not even try the essential matrix
  double min_parallax_deg = 3.0;      // median triangulation angle of the inliers
  // ... or this much once fewer than fallback_tracked_fraction of the reference's corners
  // are still tracked: the view is leaving (a fast or turning camera, forward motion whose
  // median parallax grows slowly), and waiting for min_parallax_deg would lose the
  // reference and start over. A static camera reaches neither. Forward driving loses the
  // corners before 2 deg: waiting for it started KITTI 07 at frame 40 from 135 corners
  // 25 frames (15 m) apart, whose map then drifted in scale 2x over the next 35 frames;
  // at 1.5 deg it starts from more corners sooner (docs/enode.md, "Two-view start").
  double fallback_parallax_deg = 1.5;
  double fallback_tracked_fraction = 0.4;
  // A reference whose corners are lost (fewer than min_inliers tracked) starts the map from
  // its best view so far if that view has at least this median parallax, instead of
  // starting over: a fast forward camera (KITTI at 2.3 m a frame) loses its corners before
  // 1.5 deg, and each new reference loses the frames before it. A slow camera that reaches
  // max_frames_per_reference still starts over (a later reference can reach the angles
  // above, a stronger start). The highway at 4 m a frame loses its first reference's
  // corners after a best view of 0.76 deg (174 inliers): from it every frame is tracked,
  // where 1 deg started over twice and lost 6 of 13 frames.
  double last_chance_parallax_deg = 0.7;
  int min_inliers = 60;
  double ransac_threshold_px = 1.0;
  double max_reprojection_px = 2.0;
  int max_frames_per_reference = 40;  // then restart from a newer reference frame
  bool bundle_adjust = true;  // refine the essential-matrix pose (two-view BA, Ceres)
};

struct DepthSeed {
  Eigen::Vector2f px;  // in the reference (first keyframe) image
  float inv_depth = 0.f;  // in units of the two-view baseline
};

struct TwoViewResult {
  int reference_id = 0;  // caller's id of the reference frame
  int second_id = 0;     // caller's id of the frame that gave enough parallax
  common::Rigid3d second_from_reference;  // |translation| = 1
  std::vector<DepthSeed> seeds;
  double median_parallax_deg = 0.0;
  int inliers = 0;
};

class TwoViewInitializer {
 public:
  TwoViewInitializer(const common::PinholeCamera& camera, InitializerOptions options)
      : camera_(camera), options_(options) {}

  // Adds the next frame (undistorted grey image) with the caller's id. Returns the two-view
  // geometry once the parallax is enough.
  std::optional<TwoViewResult> AddFrame(int id, const cv::Mat& image);

  // Id of the current reference frame (frames before it are no longer needed).
  int reference_id() const { return reference_id_; }
  // Why the last frame did not initialise (for the refusal message).
  const std::string& last_reason() const { return last_reason_; }
  double best_parallax_deg() const { return best_parallax_deg_; }

 private:
  // One view's corners against the reference's, with the essential-matrix pose.
  struct Geometry {
    int id = 0;  // the second view's frame
    std::vector<cv::Point2f> reference_points, current_points;
    cv::Mat mask;  // essential-matrix inliers
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();  // unit length
    double parallax_deg = 0.0;  // median, of the unrefined pose
  };

  void Restart(int id, const cv::Mat& image);
  std::optional<TwoViewResult> TryTwoView(int id);
  // The start from `g` (refined when options_.bundle_adjust) if its median parallax reaches
  // `need`; otherwise nullopt with last_reason_ saying why.
  std::optional<TwoViewResult> Solve(Geometry g, double need);
  // The reference's best view kept by TryTwoView, solved at last_chance_parallax_deg (when
  // the reference's corners are lost).
  std::optional<TwoViewResult> FromCandidate();
  // Median triangulation angle (degrees) of g's essential-matrix inliers for its pose;
  // nullopt below options_.min_inliers. Appends the seeds.
  std::optional<double> Triangulate(const Geometry& g, std::vector<DepthSeed>* seeds) const;

  common::PinholeCamera camera_;
  InitializerOptions options_;
  int reference_id_ = -1;
  int frames_since_reference_ = 0;
  size_t reference_corners_ = 0;  // corners found in the reference frame
  // Lucas-Kanade window and pyramid levels of the corner tracking.
  static inline const cv::Size kFlowWindow{21, 21};
  static constexpr int kFlowLevels = 4;
  // The two-view bundle adjustment runs only when the essential-matrix pose's median
  // parallax is at least this fraction of the parallax needed.
  static constexpr double kUnrefinedParallaxFraction = 0.5;
  std::vector<cv::Mat> previous_;  // the previous frame's flow pyramid, with derivatives
  std::vector<cv::Point2f> reference_points_, current_points_;
  std::string last_reason_ = "no frames";
  double best_parallax_deg_ = 0.0;
  std::optional<Geometry> candidate_;  // the current reference's best view (parallax)
};

}  // namespace dslam::enode
