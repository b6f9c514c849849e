#include "calibrate/calibration.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::tools {
namespace {

using common::Status;

constexpr double kPi = 3.14159265358979323846;

std::string Format(const char* format, double a, double b = 0) {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), format, a, b);
  return buffer;
}

// The names of the views with the largest RMS errors, worst first.
std::string WorstViews(const CalibrationResult& r, size_t count) {
  std::vector<size_t> order(r.views.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return r.views[a].rms_px > r.views[b].rms_px; });
  std::string out;
  for (size_t i = 0; i < std::min(count, order.size()); ++i)
    out +=
        (i ? ", " : "") + r.views[order[i]].name + Format(" (%.2f px)", r.views[order[i]].rms_px);
  return out;
}

// One run of cv::calibrateCamera over the views.
struct Fit {
  cv::Mat k, distortion, std_intrinsics;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms_px = 0;
  common::PinholeCamera camera;
};

common::Result<Fit> RunFit(const std::vector<BoardView>& views, const CalibrationOptions& options) {
  std::vector<std::vector<cv::Point3f>> board_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const BoardView& v : views) {
    board_points.push_back(v.board_points);
    image_points.push_back(v.image_points);
  }
  Fit fit;
  cv::Mat std_extrinsics, per_view;
  try {
    fit.rms_px = cv::calibrateCamera(
        board_points, image_points, views.front().image_size, fit.k, fit.distortion, fit.rvecs,
        fit.tvecs, fit.std_intrinsics, std_extrinsics, per_view,
        options.fix_k3 ? cv::CALIB_FIX_K3 : 0,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, DBL_EPSILON));
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("the fit failed: ") + e.what());
  }
  common::PinholeCamera& c = fit.camera;
  c.width = views.front().image_size.width;
  c.height = views.front().image_size.height;
  c.fx = fit.k.at<double>(0, 0);
  c.fy = fit.k.at<double>(1, 1);
  c.cx = fit.k.at<double>(0, 2);
  c.cy = fit.k.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) c.distortion[i] = fit.distortion.at<double>(i);
  DSLAM_RETURN_IF_ERROR(c.Check().WithContext("the fit gave a camera that is not valid"));
  return fit;
}

// Side of a square: the smallest distance between two of the view's board points.
double SquareSide(const BoardView& view) {
  double side = 1e9;
  for (size_t i = 0; i < view.board_points.size(); ++i)
    for (size_t j = i + 1; j < view.board_points.size(); ++j)
      side = std::min(side, cv::norm(view.board_points[i] - view.board_points[j]));
  return side;
}

// Refines the corners in the board's fronto-parallel image (after Datta, Kim and Kanade,
// 2009): the image resampled on the board plane through the fitted model, so the edges are
// straight and square there (no perspective or distortion to bias cv::cornerSubPix), the
// corners refined in it and mapped back through the same model. A corner the refinement
// moves by more than a quarter square keeps its place.
void RefineInBoardPlane(const Fit& fit, int index, BoardView* view) {
  constexpr int kPxPerSquare = 32;
  const double square = SquareSide(*view);
  const double px_per_m = kPxPerSquare / square;
  cv::Point2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const cv::Point3f& p : view->board_points) {
    lo = cv::Point2d(std::min<double>(lo.x, p.x), std::min<double>(lo.y, p.y));
    hi = cv::Point2d(std::max<double>(hi.x, p.x), std::max<double>(hi.y, p.y));
  }
  lo -= cv::Point2d(square, square);
  hi += cv::Point2d(square, square);
  const int width = static_cast<int>(std::ceil((hi.x - lo.x) * px_per_m)) + 1;
  const int height = static_cast<int>(std::ceil((hi.y - lo.y) * px_per_m)) + 1;
  std::vector<cv::Point3f> plane;
  plane.reserve(static_cast<size_t>(width) * height);
  for (int b = 0; b < height; ++b)
    for (int a = 0; a < width; ++a)
      plane.emplace_back(static_cast<float>(lo.x + a / px_per_m),
                         static_cast<float>(lo.y + b / px_per_m), 0.0f);
  std::vector<cv::Point2f> in_image;
  cv::projectPoints(plane, fit.rvecs[index], fit.tvecs[index], fit.k, fit.distortion, in_image);
  const cv::Mat map(height, width, CV_32FC2, in_image.data());
  cv::Mat board_image;
  cv::remap(view->image, board_image, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);

  std::vector<cv::Point2f> ideal, refined;
  for (const cv::Point3f& p : view->board_points)
    ideal.emplace_back(static_cast<float>((p.x - lo.x) * px_per_m),
                       static_cast<float>((p.y - lo.y) * px_per_m));
  refined = ideal;
  const double clearance = std::min(0.4, view->corner_clearance);
  RefineCorners(board_image, std::max(2, static_cast<int>(clearance * kPxPerSquare)), &refined);
  std::vector<cv::Point3f> moved = view->board_points;
  for (size_t i = 0; i < refined.size(); ++i) {
    if (cv::norm(refined[i] - ideal[i]) > 0.25 * kPxPerSquare) continue;
    moved[i] = cv::Point3f(static_cast<float>(lo.x + refined[i].x / px_per_m),
                           static_cast<float>(lo.y + refined[i].y / px_per_m), 0.0f);
  }
  std::vector<cv::Point2f> back;
  cv::projectPoints(moved, fit.rvecs[index], fit.tvecs[index], fit.k, fit.distortion, back);
  for (size_t i = 0; i < back.size(); ++i)
    if (moved[i] != view->board_points[i]) view->image_points[i] = back[i];
}

}  // namespace

Status CalibrationOptions::Check() const {
  if (min_views < 3) return Status::Error("--min-views must be >= 3");
  if (!(max_rms_px > 0)) return Status::Error("--max-rms must be > 0");
  if (!(max_focal_std > 0)) return Status::Error("max_focal_std must be > 0");
  if (refine_iterations < 0) return Status::Error("refine_iterations must be >= 0");
  return diversity.Check();
}

common::Result<CalibrationResult> Calibrate(const std::vector<BoardView>& views,
                                            const CalibrationOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  const int n = static_cast<int>(views.size());
  if (n < options.min_views)
    return Status::Error("only " + std::to_string(n) + " view" + (n == 1 ? "" : "s") +
                         " with the board found, need at least " +
                         std::to_string(options.min_views) +
                         " (check --cols/--rows: they count inner corners)");
  const cv::Size size = views.front().image_size;
  for (const BoardView& v : views) {
    if (v.image_size != size)
      return Status::Error(v.name + " is " + std::to_string(v.image_size.width) + "x" +
                           std::to_string(v.image_size.height) + ", the first view " +
                           std::to_string(size.width) + "x" + std::to_string(size.height));
    CHECK_EQ(v.image_points.size(), v.board_points.size());
  }
  // The first fit also takes the distortion out of the tilt measure; a fit that fails on
  // views too similar to fix it is reported as too similar.
  auto fit = RunFit(views, options);
  CalibrationResult result;
  result.diversity = MeasureDiversity(views, fit.ok() ? &fit->camera : nullptr);
  DSLAM_RETURN_IF_ERROR(CheckViewDiversity(result.diversity, options.diversity));
  if (!fit.ok()) return fit.status();
  std::vector<BoardView> refined = views;
  for (int iteration = 0; iteration < options.refine_iterations; ++iteration) {
    for (int i = 0; i < n; ++i)
      if (!refined[i].image.empty()) RefineInBoardPlane(*fit, i, &refined[i]);
    fit = RunFit(refined, options);
    if (!fit.ok()) return fit.status();
  }
  result.camera = fit->camera;
  result.rms_px = fit->rms_px;
  // stdDeviationsIntrinsics: fx fy cx cy k1 k2 p1 p2 k3 ...
  const cv::Mat& std_intrinsics = fit->std_intrinsics;
  result.std_fx = std_intrinsics.at<double>(0);
  result.std_fy = std_intrinsics.at<double>(1);
  result.std_cx = std_intrinsics.at<double>(2);
  result.std_cy = std_intrinsics.at<double>(3);
  for (int i = 0; i < 5; ++i) result.std_distortion[i] = std_intrinsics.at<double>(4 + i);
  const cv::Mat& k = fit->k;
  const cv::Mat& distortion = fit->distortion;
  const std::vector<cv::Mat>& rvecs = fit->rvecs;
  const std::vector<cv::Mat>& tvecs = fit->tvecs;
  for (int i = 0; i < n; ++i) {
    std::vector<cv::Point2f> projected;
    const std::vector<cv::Point3f>& board_points = refined[i].board_points;
    cv::projectPoints(board_points, rvecs[i], tvecs[i], k, distortion, projected);
    ViewError e;
    e.name = views[i].name;
    e.corners = static_cast<int>(projected.size());
    double sum_sq = 0;
    for (size_t j = 0; j < projected.size(); ++j) {
      const double d = cv::norm(projected[j] - refined[i].image_points[j]);
      sum_sq += d * d;
      e.max_px = std::max(e.max_px, d);
    }
    e.rms_px = std::sqrt(sum_sq / std::max<size_t>(1, projected.size()));
    cv::Mat r;
    cv::Rodrigues(rvecs[i], r);
    e.tilt_deg = std::acos(std::min(1.0, std::abs(r.at<double>(2, 2)))) * 180.0 / kPi;
    cv::Point3d centre;
    for (const cv::Point3f& p : board_points) centre += cv::Point3d(p);
    centre /= static_cast<double>(board_points.size());
    const cv::Mat centre_cam = r * cv::Mat(centre) + tvecs[i];
    e.distance_m = cv::norm(centre_cam);
    result.views.push_back(e);
  }
  return result;
}

Status CheckQuality(const CalibrationResult& r, const CalibrationOptions& options) {
  if (r.rms_px > options.max_rms_px)
    return Status::Error(
        "RMS reprojection error " + Format("%.2f px", r.rms_px) + " is above " +
        Format("%.2f px", options.max_rms_px) + " (worst views: " + WorstViews(r, 3) +
        "); blurred or moving images, a board that is not flat or wrong --square/--cols/--rows?");
  const double std_f = std::max(r.std_fx / r.camera.fx, r.std_fy / r.camera.fy);
  if (!(std_f <= options.max_focal_std))
    return Status::Error(
        "the views do not fix the focal length: fx " +
        Format("%.1f +- %.1f", r.camera.fx, r.std_fx) + ", fy " +
        Format("%.1f +- %.1f", r.camera.fy, r.std_fy) + " (" +
        Format("%.1f%%, need <= %.1f%%", 100 * std_f, 100 * options.max_focal_std) +
        "); add views with the board tilted 30-45 degrees");
  return Status::Ok();
}

std::string FormatReport(const CalibrationResult& r) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-28s %7s %8s %8s %9s %7s\n", "view", "corners", "rms_px",
                "max_px", "tilt_deg", "dist_m");
  out += line;
  for (const ViewError& v : r.views) {
    std::snprintf(line, sizeof(line), "%-28s %7d %8.3f %8.3f %9.1f %7.3f\n", v.name.c_str(),
                  v.corners, v.rms_px, v.max_px, v.tilt_deg, v.distance_m);
    out += line;
  }
  out += r.diversity.ToString() + "\n";
  double max_px = 0;
  for (const ViewError& v : r.views) max_px = std::max(max_px, v.max_px);
  std::snprintf(line, sizeof(line),
                "RMS reprojection error %.3f px (largest corner error %.3f px)\n", r.rms_px,
                max_px);
  out += line;
  const common::PinholeCamera& c = r.camera;
  std::snprintf(line, sizeof(line),
                "fx %.2f +- %.2f  fy %.2f +- %.2f  cx %.2f +- %.2f  cy %.2f +- %.2f  (%dx%d)\n",
                c.fx, r.std_fx, c.fy, r.std_fy, c.cx, r.std_cx, c.cy, r.std_cy, c.width, c.height);
  out += line;
  std::snprintf(line, sizeof(line), "k1 %.5f  k2 %.5f  p1 %.6f  p2 %.6f  k3 %.5f\n",
                c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3],
                c.distortion[4]);
  out += line;
  return out;
}

}  // namespace dslam::tools
