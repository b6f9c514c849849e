// Camera calibration from views of a flat board (dslam-calibrate, docs/calibration.md):
// the fit of the pinhole + radial-tangential model (k1 k2 p1 p2 k3, OpenCV's) with its
// refusals and its report. The order of use: DetectBoard per image -> Calibrate (count
// and diversity checks, then the fit) -> CheckQuality (RMS and focal-length uncertainty)
// -> common::WriteOpenCvYaml.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "calibrate/board_detection.h"
#include "calibrate/view_diversity.h"
#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"

namespace dslam::tools {

struct CalibrationOptions {
  int min_views = 8;
  DiversityOptions diversity;
  double max_rms_px = 1.0;
  // The fit's standard deviation of fx and fy, relative: above this the views do not fix the
  // focal length even when they passed the diversity check.
  double max_focal_std = 0.01;
  // k3 = 0, as ROS's camera_calibration does by default: with the corners of a webcam's
  // views rarely reaching the image corners, a free k3 extrapolates there by up to 1 px on
  // the rendered views (k1 k2 alone: 0.2 px). Free it (--fit-k3) for strong wide-angle lenses.
  bool fix_k3 = true;
  // Fit, refine every view's corners in its fronto-parallel image, fit again (views that
  // carry their image); 0 = the detector's corners only.
  int refine_iterations = 2;
  common::Status Check() const;
};

struct ViewError {
  std::string name;
  int corners = 0;
  double rms_px = 0;
  double max_px = 0;
  double tilt_deg = 0;    // angle between the board's normal and the optical axis (fitted)
  double distance_m = 0;  // of the board's centre (fitted)
};

struct CalibrationResult {
  common::PinholeCamera camera;
  double rms_px = 0;                                      // over all corners of all views
  std::vector<ViewError> views;                           // in the order given
  double std_fx = 0, std_fy = 0, std_cx = 0, std_cy = 0;  // the fit's standard deviations
  std::array<double, 5> std_distortion{};
  ViewDiversity diversity;
};

// Refuses (error) too few views (fewer than min_views) and too similar views, then fits.
common::Result<CalibrationResult> Calibrate(const std::vector<BoardView>& views,
                                            const CalibrationOptions& options);
// Refuses a fit whose RMS error exceeds max_rms_px or whose focal length is uncertain.
common::Status CheckQuality(const CalibrationResult& result, const CalibrationOptions& options);

// The per-view table, the spread, the RMS and the intrinsics, for stdout.
std::string FormatReport(const CalibrationResult& result);

}  // namespace dslam::tools
