// Estimates the radial distortion left in a camera's images by its calibration (docs/enode.md,
// "Lens self-calibration"): corners tracked through the first frames of a replay, a small
// structure from motion (two-view start, then each frame by PnP and new points by
// triangulation) and a bundle adjustment whose projection carries one radial term,
// u = f x (1 + k1 r^2) + c over the normalised coordinates of the images as the calibration
// undistorts them. KITTI's rectified images keep k1 = +0.02-0.03 of it: tracking and mapping
// take the shortfall at the image's sides for scale growth while the car turns.
//
// The term is only observable when the camera turns (corners cross the image); below
// min_rotation_deg, with too few points, or when the estimate is smaller than min_abs_k1,
// nothing is applied. Deterministic: OpenCV's random generator is seeded, Ceres runs on one
// thread.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"

namespace dslam::enode {

struct LensSelfCalibrationOptions {
  // Frames read from the first at most, and the turn after which no more are read (the
  // estimate needs corners that cross the image, not more of the same view).
  int max_frames = 40;
  double enough_rotation_deg = 60.0;
  // Below this rotation over the frames read the term is not estimated.
  double min_rotation_deg = 15.0;
  // Corners kept tracked (re-detected below 70 % of it), their spacing and the
  // forward-backward check of the pyramidal Lucas-Kanade tracker.
  int corners = 500;
  double corner_spacing_px = 12.0;
  double max_forward_backward_px = 0.5;
  // The two-view start: the first frame whose tracked corners moved this far (median).
  double start_displacement_px = 20.0;
  // A point is triangulated once its rays meet at this angle at least.
  double min_triangulation_deg = 1.0;
  int min_points = 150;
  // Prior on k1 (standard deviation) and the band an applied estimate must lie in.
  double prior_sigma = 0.05;
  double min_abs_k1 = 0.005;
  double max_abs_k1 = 0.08;
  int max_iterations = 10;  // per solve (three of them)

  common::Status Check() const;
};

struct LensSelfCalibrationResult {
  bool estimated = false;  // the bundle adjustment ran
  bool applied = false;    // k1 is large enough and within the band
  double k1 = 0.0;         // the estimate (also when not applied)
  double rotation_deg = 0.0;
  double median_parallax_deg = 0.0;  // of the points, between their first and last rays
  int frames = 0, points = 0, observations = 0;
  std::string message;  // why nothing was applied, or what was
};

// Feeds frames in order; Done() says when enough have been seen. `camera` is the pinhole
// model of the images as given (already undistorted by the calibration, if it has a model).
class LensSelfCalibration {
 public:
  LensSelfCalibration(const common::PinholeCamera& camera, LensSelfCalibrationOptions options);

  // Keeps one CV_8UC1 frame of the camera's size (an error for any other, which is left out)
  // and measures the turn since the one before.
  common::Status Add(const cv::Mat& image);
  bool Done() const;
  // Corner tracks through the frames added so far, structure from motion and the
  // adjustment.
  LensSelfCalibrationResult Solve() const;

 private:
  struct Track {
    std::vector<int> frames;
    std::vector<cv::Point2f> pixels;
  };
  // Corners tracked through the frames added, re-detected as they are lost.
  std::vector<Track> TrackCorners() const;
  void Detect(const cv::Mat& image, int frame, std::vector<Track>* tracks, std::vector<int>* active) const;

  common::PinholeCamera camera_;
  LensSelfCalibrationOptions options_;
  std::vector<cv::Mat> images_;
  cv::Mat previous_small_, hanning_;  // for the turn between frames
  int frames_ = 0;
  double turn_deg_ = 0.0;  // over the frames added, each since the one before
};

// The camera with the estimated radial term added to its first distortion coefficient (the
// images as the calibration undistorts them get k1 on top; for a camera without a model,
// exactly the estimate).
common::PinholeCamera WithRadialCorrection(const common::PinholeCamera& camera, double k1);

}  // namespace dslam::enode
