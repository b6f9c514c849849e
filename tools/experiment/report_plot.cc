#include "experiment/report_plot.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::tools {
namespace {

std::string Fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// One panel: bars in [x0, x0 + w) x [y0, y0 + h), values scaled so that the larger of the
// largest value and 1.25 * bar fits.
void Panel(cv::Mat& img, const std::vector<TrialErrors>& trials, bool translation, double bar,
           const std::string& label, int x0, int y0, int w, int h) {
  double top = 1.25 * bar;
  for (const auto& t : trials)
    if (t.scored) top = std::max(top, translation ? t.translation_cm : t.rotation_deg);
  const cv::Scalar ink(40, 40, 40), ok(200, 140, 40), over(60, 60, 220), miss(150, 150, 150);
  cv::rectangle(img, {x0, y0}, {x0 + w, y0 + h}, ink, 1);
  const double bw = static_cast<double>(w) / std::max<size_t>(1, trials.size());
  auto ypx = [&](double v) { return y0 + h - static_cast<int>(v / top * h); };
  for (size_t i = 0; i < trials.size(); ++i) {
    const auto& t = trials[i];
    const int xa = x0 + static_cast<int>(i * bw) + 1, xb = x0 + static_cast<int>((i + 1) * bw) - 1;
    if (!t.merged || !t.scored) {
      cv::line(img, {(xa + xb) / 2, y0 + h - 12}, {(xa + xb) / 2, y0 + h}, miss, 2);
      continue;
    }
    const double v = translation ? t.translation_cm : t.rotation_deg;
    cv::rectangle(img, {xa, ypx(v)}, {std::max(xa, xb), y0 + h}, v <= bar ? ok : over, cv::FILLED);
  }
  cv::line(img, {x0, ypx(bar)}, {x0 + w, ypx(bar)}, over, 1, cv::LINE_AA);
  cv::putText(img, "bar " + Fixed(bar, 1), {x0 + w + 6, ypx(bar) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              over, 1, cv::LINE_AA);
  cv::putText(img, Fixed(top, 2), {x0 + w + 6, y0 + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4, ink, 1,
              cv::LINE_AA);
  cv::putText(img, "0", {x0 + w + 6, y0 + h}, cv::FONT_HERSHEY_SIMPLEX, 0.4, ink, 1, cv::LINE_AA);
  cv::putText(img, label, {x0, y0 - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.5, ink, 1, cv::LINE_AA);
}

}  // namespace

common::Status PlotTrialErrors(const std::vector<TrialErrors>& trials, double bar_cm, double bar_deg,
                               const std::string& title, const std::string& png_path) {
  if (trials.empty()) return common::Status::Error("plot: no trials");
  const int width = 900, height = 560, x0 = 50, w = width - 130, h = 200;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(img, title, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  Panel(img, trials, true, bar_cm, "translation error (cm) per trial", x0, 60, w, h);
  Panel(img, trials, false, bar_deg, "rotation error (deg) per trial", x0, 60 + h + 50, w, h);
  cv::putText(img, "grey tick: no merge", {x0, height - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) return common::Status::Error("cannot write plot " + png_path);
  return common::Status::Ok();
}

namespace {

cv::Scalar RecallColour(double recall) {  // BGR, red (0) -> yellow -> green (1)
  const double r = std::clamp(recall, 0.0, 1.0);
  return r < 0.5 ? cv::Scalar(80, 80 + 320 * r, 230) : cv::Scalar(80, 230, 230 - 300 * (r - 0.5));
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double size = 0.42) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
}

}  // namespace

common::Status PlotRecall(const RecallFigure& f, const std::string& png_path) {
  const size_t rows = f.row_labels.size(), cols = f.column_labels.size();
  if (rows == 0 || cols == 0 || f.detected.size() != rows || f.pairs.size() != rows ||
      f.roll_detected.size() != f.roll_labels.size() || f.roll_pairs.size() != f.roll_labels.size())
    return common::Status::Error("plot: inconsistent recall figure");
  const int cell_w = 120, cell_h = 44, x0 = 100, y0 = 80;
  const int grid_w = static_cast<int>(cols) * cell_w, grid_h = static_cast<int>(rows) * cell_h;
  const int bars_x0 = x0 + grid_w + 120, bar_h = 26, bars_w = 240;
  const int width = bars_x0 + bars_w + 80;
  const int height = std::max(y0 + grid_h, y0 + static_cast<int>(f.roll_labels.size()) * bar_h) + 60;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  Text(img, f.title, {10, 24}, 0.55);
  Text(img, "viewpoint angle (rows) x distance ratio (columns)", {x0, y0 - 30});
  for (size_t c = 0; c < cols; ++c) Text(img, f.column_labels[c], {x0 + static_cast<int>(c) * cell_w + 8, y0 - 8});
  for (size_t r = 0; r < rows; ++r) {
    const int y = y0 + static_cast<int>(r) * cell_h;
    Text(img, f.row_labels[r], {8, y + cell_h / 2 + 5});
    if (f.detected[r].size() != cols || f.pairs[r].size() != cols)
      return common::Status::Error("plot: inconsistent recall row");
    for (size_t c = 0; c < cols; ++c) {
      const int x = x0 + static_cast<int>(c) * cell_w;
      const int n = f.pairs[r][c];
      const double recall = n > 0 ? static_cast<double>(f.detected[r][c]) / n : 0.0;
      cv::rectangle(img, {x, y}, {x + cell_w, y + cell_h}, n > 0 ? RecallColour(recall) : cv::Scalar(235, 235, 235),
                    cv::FILLED);
      cv::rectangle(img, {x, y}, {x + cell_w, y + cell_h}, cv::Scalar(255, 255, 255), 1);
      Text(img, n > 0 ? Fixed(100 * recall, 0) + " % of " + std::to_string(n) : "-", {x + 10, y + cell_h / 2 + 5});
    }
  }
  Text(img, "recall by roll (all angles)", {bars_x0 - 60, y0 - 30});
  for (size_t i = 0; i < f.roll_labels.size(); ++i) {
    const int y = y0 + static_cast<int>(i) * bar_h;
    const int n = f.roll_pairs[i];
    const double recall = n > 0 ? static_cast<double>(f.roll_detected[i]) / n : 0.0;
    Text(img, f.roll_labels[i], {bars_x0 - 110, y + bar_h / 2 + 5});
    cv::rectangle(img, {bars_x0, y + 3}, {bars_x0 + bars_w, y + bar_h - 3}, cv::Scalar(225, 225, 225), cv::FILLED);
    cv::rectangle(img, {bars_x0, y + 3}, {bars_x0 + static_cast<int>(recall * bars_w), y + bar_h - 3},
                  RecallColour(recall), cv::FILLED);
    Text(img, n > 0 ? Fixed(100 * recall, 0) + " %" : "-", {bars_x0 + bars_w + 6, y + bar_h / 2 + 5});
  }
  if (!cv::imwrite(png_path, img)) return common::Status::Error("cannot write plot " + png_path);
  return common::Status::Ok();
}

common::Status PlotMapFromAbove(const MapFigure& f, const std::string& png_path, int size_px) {
  std::vector<Eigen::Vector3d> all;
  for (const auto& path : f.ground_truth) all.insert(all.end(), path.begin(), path.end());
  if (all.size() < 2) return common::Status::Error("map plot: needs ground truth");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : all) mean += p;
  mean /= static_cast<double>(all.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : all) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d ax = eig.eigenvectors().col(2), ay = eig.eigenvectors().col(1);
  auto to2d = [&](const Eigen::Vector3d& x) { return Eigen::Vector2d((x - mean).dot(ax), (x - mean).dot(ay)); };
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const std::vector<Eigen::Vector3d>* points : {&std::as_const(all), &f.own, &f.peers})
    for (const auto& p : *points) {
      lo = lo.cwiseMin(to2d(p));
      hi = hi.cwiseMax(to2d(p));
    }
  const int margin = 40;
  const double scale = (size_px - 2 * margin) / std::max(1e-9, (hi - lo).maxCoeff());
  // The shorter side centred.
  const Eigen::Vector2d offset = 0.5 * (Eigen::Vector2d::Constant((hi - lo).maxCoeff()) - (hi - lo));
  auto px = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector2d q = (to2d(x) - lo + offset) * scale;
    return cv::Point(margin + static_cast<int>(q.x()), size_px - margin - static_cast<int>(q.y()));
  };
  const cv::Scalar grey(150, 150, 150), blue(220, 120, 20), orange(30, 140, 250), ink(0, 0, 0);
  cv::Mat img(size_px, size_px, CV_8UC3, cv::Scalar(255, 255, 255));
  for (const auto& path : f.ground_truth)
    for (size_t i = 1; i < path.size(); ++i) cv::line(img, px(path[i - 1]), px(path[i]), grey, 3, cv::LINE_AA);
  for (const auto& p : f.own) cv::circle(img, px(p), 4, blue, cv::FILLED, cv::LINE_AA);
  for (const auto& p : f.peers) cv::circle(img, px(p), 3, orange, cv::FILLED, cv::LINE_AA);
  cv::putText(img, f.title, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, ink, 1, cv::LINE_AA);
  cv::putText(img, "ground truth", {10, size_px - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, grey, 1, cv::LINE_AA);
  cv::putText(img, "own keyframes", {140, size_px - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, blue, 1, cv::LINE_AA);
  cv::putText(img, "peers' keyframes", {290, size_px - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, orange, 1,
              cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) return common::Status::Error("cannot write plot " + png_path);
  return common::Status::Ok();
}

}  // namespace dslam::tools
