#include "calibrate/view_diversity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::tools {
namespace {

using common::Status;

constexpr int kGridCols = 8, kGridRows = 6;

std::string Format(const char* format, double a, double b = 0) {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), format, a, b);
  return buffer;
}

// Mean distance the board's corners moved between two detections. A chessboard lists the
// same corners every time but its order can flip end to end between frames: the smaller of
// both orders. A ChArUco view lists the corners it saw: those seen in both.
double MeanMotion(const BoardView& a, const BoardView& b) {
  constexpr double kFar = 1e9;
  const size_t n = a.image_points.size();
  if (a.board_points == b.board_points) {
    if (n == 0) return kFar;
    double direct = 0, reversed = 0;
    for (size_t i = 0; i < n; ++i) {
      direct += cv::norm(a.image_points[i] - b.image_points[i]);
      reversed += cv::norm(a.image_points[i] - b.image_points[n - 1 - i]);
    }
    return std::min(direct, reversed) / static_cast<double>(n);
  }
  double sum = 0;
  int common = 0;
  for (size_t i = 0; i < n; ++i)
    for (size_t k = 0; k < b.board_points.size(); ++k)
      if (a.board_points[i] == b.board_points[k]) {
        sum += cv::norm(a.image_points[i] - b.image_points[k]);
        ++common;
      }
  return common > 0 ? sum / common : kFar;
}

}  // namespace

ViewGeometry MeasureView(const BoardView& view, const common::PinholeCamera* camera) {
  CHECK_GE(view.image_points.size(), 4u);
  ViewGeometry g;
  for (const cv::Point2f& p : view.image_points) g.centre_px += cv::Point2d(p);
  g.centre_px /= static_cast<double>(view.image_points.size());
  std::vector<cv::Point2f> hull;
  cv::convexHull(view.image_points, hull);
  g.size = std::sqrt(cv::contourArea(hull) / view.image_size.area());
  std::vector<cv::Point2f> points = view.image_points;
  if (camera && camera->HasDistortion())
    cv::undistortPoints(
        view.image_points, points, camera->CvK(), camera->CvDistortion(), cv::noArray(),
        camera->CvK(), cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-9));

  // image ~ H * (X, Y, 1): H = K [r1 r2 t] up to scale, and K's last row is (0 0 1), so
  // w = H(2,:) (X, Y, 1) is the depth of (X, Y) up to one scale factor.
  std::vector<cv::Point2f> plane;
  for (const cv::Point3f& p : view.board_points) plane.emplace_back(p.x, p.y);
  const cv::Mat h = cv::findHomography(plane, points, 0);
  if (h.empty()) return g;
  std::vector<double> w;
  double w_mean = 0;
  for (const cv::Point2f& p : plane) {
    w.push_back(h.at<double>(2, 0) * p.x + h.at<double>(2, 1) * p.y + h.at<double>(2, 2));
    w_mean += w.back();
  }
  w_mean /= static_cast<double>(w.size());
  const auto [w_min, w_max] = std::minmax_element(w.begin(), w.end());
  const double relative_range = (*w_max - *w_min) / std::abs(w_mean);
  // Direction: 1/depth is affine in the image, a + b u + c v; the board recedes along -(b, c).
  cv::Mat a(static_cast<int>(w.size()), 3, CV_64F), rhs(static_cast<int>(w.size()), 1, CV_64F);
  for (size_t i = 0; i < w.size(); ++i) {
    const int r = static_cast<int>(i);
    a.at<double>(r, 0) = 1.0;
    a.at<double>(r, 1) = (points[i].x - g.centre_px.x) / view.image_size.width;
    a.at<double>(r, 2) = (points[i].y - g.centre_px.y) / view.image_size.width;
    rhs.at<double>(r, 0) = w_mean / w[i];
  }
  cv::Mat coefficients;
  if (!cv::solve(a, rhs, coefficients, cv::DECOMP_SVD)) return g;
  const cv::Point2d gradient(coefficients.at<double>(1), coefficients.at<double>(2));
  const double norm = cv::norm(gradient);
  if (norm > 1e-12 && std::isfinite(relative_range)) g.tilt = -gradient * (relative_range / norm);
  return g;
}

Status DiversityOptions::Check() const {
  if (!(min_coverage >= 0 && min_coverage <= 1))
    return Status::Error("--min-coverage must be in [0, 1]");
  if (!(min_tilt >= 0)) return Status::Error("--min-tilt must be >= 0");
  return Status::Ok();
}

std::string ViewDiversity::ToString() const {
  return std::to_string(views) + " views: coverage " + Format("%.0f%%", 100 * coverage) +
         " of the image, tilt strength " + Format("%.2f", tilt_strength) + ", centre spread " +
         Format("%.0f%% x %.0f%%", 100 * centre_spread.x, 100 * centre_spread.y) +
         " of the image, board size " + Format("%.0f%%..%.0f%%", 100 * size_min, 100 * size_max);
}

ViewDiversity MeasureDiversity(const std::vector<BoardView>& views,
                               const common::PinholeCamera* camera) {
  ViewDiversity d;
  d.views = static_cast<int>(views.size());
  if (views.empty()) return d;
  std::set<int> cells;
  double sxx = 0, sxy = 0, syy = 0;
  cv::Point2d mean, mean_sq;
  d.size_min = 1e9;
  for (const BoardView& v : views) {
    for (const cv::Point2f& p : v.image_points) {
      const int cx =
          std::clamp(static_cast<int>(p.x * kGridCols / v.image_size.width), 0, kGridCols - 1);
      const int cy =
          std::clamp(static_cast<int>(p.y * kGridRows / v.image_size.height), 0, kGridRows - 1);
      cells.insert(cy * kGridCols + cx);
    }
    const ViewGeometry g = MeasureView(v, camera);
    sxx += g.tilt.x * g.tilt.x;
    sxy += g.tilt.x * g.tilt.y;
    syy += g.tilt.y * g.tilt.y;
    const cv::Point2d c(g.centre_px.x / v.image_size.width, g.centre_px.y / v.image_size.height);
    mean += c;
    mean_sq += cv::Point2d(c.x * c.x, c.y * c.y);
    d.size_min = std::min(d.size_min, g.size);
    d.size_max = std::max(d.size_max, g.size);
  }
  d.coverage = static_cast<double>(cells.size()) / (kGridCols * kGridRows);
  // Smaller eigenvalue of [sxx sxy; sxy syy].
  const double half_trace = 0.5 * (sxx + syy);
  const double lambda_min = half_trace - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  d.tilt_strength = std::sqrt(std::max(0.0, lambda_min));
  const double n = static_cast<double>(views.size());
  mean /= n;
  mean_sq /= n;
  d.centre_spread = cv::Point2d(std::sqrt(std::max(0.0, mean_sq.x - mean.x * mean.x)),
                                std::sqrt(std::max(0.0, mean_sq.y - mean.y * mean.y)));
  return d;
}

Status CheckViewDiversity(const ViewDiversity& d, const DiversityOptions& options) {
  std::string problems;
  if (d.tilt_strength < options.min_tilt)
    problems += "\n  tilt strength " + Format("%.3f", d.tilt_strength) + ", need " +
                Format("%.2f", options.min_tilt) +
                ": the focal length is not fixed by boards facing the camera (or all "
                "parallel); turn the board 30-45 degrees left, right, up and down in some views";
  if (d.coverage < options.min_coverage)
    problems += "\n  corners cover " + Format("%.0f%%", 100 * d.coverage) +
                " of the image (8x6 cells), need " + Format("%.0f%%", 100 * options.min_coverage) +
                ": the distortion is only known where corners were seen; move the board into "
                "the corners and along the edges of the image";
  if (problems.empty()) return Status::Ok();
  return Status::Error("the " + std::to_string(d.views) + " views are too similar:" + problems);
}

bool ViewSelector::Offer(const std::optional<BoardView>& view) {
  if (!view) {
    previous_.reset();
    return false;
  }
  const bool still = previous_ && MeanMotion(*previous_, *view) <= options_.max_motion_px;
  previous_ = view;
  if (!still) return false;
  const ViewGeometry g = MeasureView(*view);
  const double diagonal = std::hypot(view->image_size.width, view->image_size.height);
  for (const ViewGeometry& t : taken_geometry_) {
    const bool differs =
        cv::norm(g.centre_px - t.centre_px) >= options_.min_centre * diagonal ||
        std::abs(g.size - t.size) >= options_.min_size * std::max(g.size, t.size) ||
        cv::norm(g.tilt - t.tilt) >= options_.min_tilt;
    if (!differs) return false;
  }
  taken_.push_back(*view);
  taken_geometry_.push_back(g);
  return true;
}

}  // namespace dslam::tools
