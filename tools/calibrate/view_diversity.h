// Whether a set of board views can fix the intrinsics, measured from the images alone
// (docs/calibration.md, "Which views"), and the live capture's choice of views.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibrate/board_detection.h"
#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"

namespace dslam::tools {

// What one view shows of the geometry, from the image alone (no intrinsics needed).
struct ViewGeometry {
  cv::Point2d centre_px;  // mean of the corners
  double size = 0;        // sqrt(area of the corners' hull / image area)
  // Tilt: the depth range over the board's corners divided by its mean depth (exact from
  // the board-to-image homography's last row, which intrinsics do not touch), times the
  // unit vector of the direction in the image in which the board recedes. 0 = fronto-parallel.
  cv::Point2d tilt;
};
// With a camera, the tilt is measured on the corners undistorted by it (barrel distortion
// alone bends an off-centre board's image as if it were tilted).
ViewGeometry MeasureView(const BoardView& view, const common::PinholeCamera* camera = nullptr);

// The spread of a set of views, and the criterion (docs/calibration.md):
// - coverage: fraction of the cells of an 8x6 grid over the image that hold a corner of
//   some view (the distortion is only known where corners were seen);
// - tilt strength: sqrt of the smaller eigenvalue of sum_i tilt_i tilt_i^T (tilts measured
//   without the distortion when a camera is given: Calibrate gives its first fit). It is large
//   only when views tilt the board both left/right and up/down; fronto-parallel views (or
//   all boards parallel to each other) leave the focal length undetermined and give ~0.
struct DiversityOptions {
  double min_coverage = 0.5;
  double min_tilt = 0.1;
  common::Status Check() const;
};
struct ViewDiversity {
  int views = 0;
  double coverage = 0;
  double tilt_strength = 0;
  cv::Point2d centre_spread;  // standard deviation of the centres / image width, height
  double size_min = 0, size_max = 0;
  std::string ToString() const;
};
ViewDiversity MeasureDiversity(const std::vector<BoardView>& views,
                               const common::PinholeCamera* camera = nullptr);
// Ok, or why the views are too similar (with what to do about it).
common::Status CheckViewDiversity(const ViewDiversity& diversity, const DiversityOptions& options);

// Live capture: takes a view when it differs from every view taken so far by its centre
// (>= min_centre of the image diagonal), its size (>= min_size relative) or its tilt
// (>= min_tilt), and the board held still (corners moved <= max_motion_px on average since
// the previous frame; the first sighting only arms this).
struct SelectorOptions {
  double min_centre = 0.08;
  double min_size = 0.15;
  double min_tilt = 0.08;
  double max_motion_px = 2.0;
};
class ViewSelector {
 public:
  explicit ViewSelector(SelectorOptions options = {}) : options_(options) {}
  // A frame's detection (nullopt = no board). True when the view is taken.
  bool Offer(const std::optional<BoardView>& view);
  const std::vector<BoardView>& taken() const { return taken_; }

 private:
  SelectorOptions options_;
  std::optional<BoardView> previous_;
  std::vector<BoardView> taken_;
  std::vector<ViewGeometry> taken_geometry_;
};

}  // namespace dslam::tools
