#include "experiment/report_plot.h"

#include <algorithm>
#include <cstdio>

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

}  // namespace dslam::tools
