// What a window solve's refined points say about the rest of their keyframe's depth
// (docs/enode.md, "Local window"). The solve refines a few hundred points per keyframe; the
// other pixels (tens of thousands) follow a smooth field fitted to the points' changes:
//   log(refined / prior inverse depth) ~ c0 + c1 xn + c2 yn + c3 log(d / d_median)
// with xn, yn the pixel relative to the image centre in half-widths / half-heights. A
// rotation error while the camera turns leaves such a field in the depth filter's map (one
// side too near, the far points too far); the window's points see it, the median change
// alone (one factor for every pixel) does not carry it to the rest.
#pragma once

#include <vector>

#include "enode/window/photometric_window.h"

namespace dslam::enode {

struct DepthChangeOptions {
  int min_points = 40;          // fewer refined points: the median change alone
  double outlier_mads = 3.0;    // changes this many MADs from the median are left out
  double min_mad = 0.005;       // floor of the MAD (log units)
  double slope_sigma = 0.05;    // prior on each slope (c1..c3), log units per unit
  bool Check() const {
    return min_points >= 4 && outlier_mads > 0 && min_mad > 0 && slope_sigma > 0;
  }
};

class DepthChange {
 public:
  DepthChange() = default;
  // Fitted to the refined points of one keyframe of width x height pixels: each point
  // weighted by the information the solve has on its log inverse depth (refined d^2 over
  // its posterior variance), the slopes held near 0 by their prior. With too few points
  // or a degenerate fit, the median change over the refined points (1 when none).
  static DepthChange Fit(const std::vector<WindowPoint>& points, int width, int height,
                         const DepthChangeOptions& options = {});
  // The median of refined / prior over the refined points (1 when none): one factor.
  static DepthChange Median(const std::vector<WindowPoint>& points);

  // Factor for the inverse depth d at pixel (x, y); d <= 0 gets the constant term only.
  double At(double x, double y, double d) const;
  // The median change over the refined points.
  double median() const { return median_; }
  bool fitted() const { return fitted_; }
  const double* coefficients() const { return c_; }

 private:
  double c_[4] = {0, 0, 0, 0};
  double median_ = 1.0;   // the median change, exactly
  double centre_ = 1.0;   // exp(c0)
  bool fitted_ = false;  // false: every pixel gets median_
  double cx_ = 0, cy_ = 0, sx_ = 1, sy_ = 1, log_d_median_ = 0;
};

}  // namespace dslam::enode
