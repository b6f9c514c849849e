#include "inspect/keyframe_inspect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "common/core/percentile.h"

namespace dslam::tools {
namespace {

const cv::Scalar kInlier(60, 220, 60);
const cv::Scalar kOutlier(40, 40, 230);
constexpr int kCaption = 22;

std::vector<float> ValidValues(const cv::Mat& values, const cv::Mat& inv_depth) {
  std::vector<float> out;
  if (values.empty() || inv_depth.empty()) return out;
  for (int y = 0; y < values.rows; ++y)
    for (int x = 0; x < values.cols; ++x)
      if (inv_depth.at<float>(y, x) > 0) out.push_back(values.at<float>(y, x));
  return out;
}

PanelRange Percentiles(std::vector<float> v, bool log_scale) {
  PanelRange r;
  r.log_scale = log_scale;
  if (log_scale) {
    v.erase(std::remove_if(v.begin(), v.end(), [](float x) { return !(x > 0); }), v.end());
    for (float& x : v) x = std::log10(x);
  }
  if (v.empty()) return r;
  r.lo = common::Percentile(v, 0.02);
  r.hi = common::Percentile(std::move(v), 0.98);
  if (r.hi <= r.lo) r.hi = r.lo + (log_scale ? 1.0 : std::max(1e-6, std::abs(r.lo) * 1e-3));
  return r;
}

cv::Mat Caption(cv::Mat panel, const std::string& text) {
  cv::Mat out(panel.rows + kCaption, panel.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  panel.copyTo(out(cv::Rect(0, 0, panel.cols, panel.rows)));
  cv::putText(out, text, {4, panel.rows + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

cv::Mat Bgr(const cv::Mat& grey) {
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  return out;
}

std::string Format(const char* fmt, double a, double b) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), fmt, a, b);
  return buf;
}

}  // namespace

PanelRange InverseDepthRange(const common::Keyframe& kf) {
  return Percentiles(ValidValues(kf.inv_depth, kf.inv_depth), false);
}

PanelRange VarianceRange(const common::Keyframe& kf) {
  return Percentiles(ValidValues(kf.variance, kf.inv_depth), true);
}

cv::Mat PseudoColour(const cv::Mat& values, const cv::Mat& inv_depth, const PanelRange& range) {
  CHECK_EQ(values.type(), CV_32FC1);
  CHECK(values.size() == inv_depth.size());
  cv::Mat index(values.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat valid(values.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < values.rows; ++y)
    for (int x = 0; x < values.cols; ++x) {
      if (!(inv_depth.at<float>(y, x) > 0)) continue;
      double v = values.at<float>(y, x);
      if (range.log_scale) v = v > 0 ? std::log10(v) : range.lo;
      const double t = std::clamp((v - range.lo) / (range.hi - range.lo), 0.0, 1.0);
      index.at<uint8_t>(y, x) = static_cast<uint8_t>(std::lround(t * 255));
      valid.at<uint8_t>(y, x) = 255;
    }
  cv::Mat colour;
  cv::applyColorMap(index, colour, cv::COLORMAP_JET);
  cv::Mat out(values.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  colour.copyTo(out, valid);
  return out;
}

cv::Mat KeyframePanels(const common::Keyframe& kf) {
  const PanelRange d = InverseDepthRange(kf);
  const PanelRange v = VarianceRange(kf);
  const int valid = kf.inv_depth.empty() ? 0 : cv::countNonZero(kf.inv_depth > 0);
  std::vector<cv::Mat> panels = {
      Caption(Bgr(kf.image), "keyframe " + kf.id.ToString() + ", t " +
                                 Format("%.3f s, %.0f features", kf.timestamp_s,
                                        static_cast<double>(kf.features.size()))),
      Caption(PseudoColour(kf.inv_depth, kf.inv_depth, d),
              Format("inverse depth %.3g (blue) .. %.3g (red)", d.lo, d.hi) + ", " +
                  std::to_string(valid) + " px"),
      Caption(PseudoColour(kf.variance, kf.inv_depth, v),
              Format("variance 1e%.1f (blue) .. 1e%.1f (red)", v.lo, v.hi))};
  cv::Mat out;
  cv::hconcat(panels, out);
  return out;
}

common::Result<PairInspection> InspectPair(const common::Keyframe& a, const common::Keyframe& b,
                                           const common::KeyframeMatchOptions& options) {
  if (a.descriptors.empty() || b.descriptors.empty())
    return common::Status::Error("keyframe " + (a.descriptors.empty() ? a.id : b.id).ToString() +
                                 " has no feature descriptors");
  auto matches = common::MatchDescriptors(a.descriptors, b.descriptors, a.descriptor_type,
                                          options.match);
  if (!matches.ok()) return matches.status();
  PairInspection out;
  out.matches = static_cast<int>(matches->size());
  std::set<std::pair<int, int>> inliers;
  auto sim3 = common::EstimateKeyframeSim3(a, b, options, *matches);
  if (sim3.ok()) {
    out.ransac_ok = true;
    out.b_from_a = sim3->b_from_a;
    for (const auto& p : sim3->inlier_pairs) inliers.insert(p);
  } else {
    out.ransac_message = sim3.message();
  }
  out.inliers = static_cast<int>(inliers.size());

  const int rows = std::max(a.image.rows, b.image.rows);
  cv::Mat canvas(rows, a.image.cols + b.image.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  Bgr(a.image).copyTo(canvas(cv::Rect(0, 0, a.image.cols, a.image.rows)));
  Bgr(b.image).copyTo(canvas(cv::Rect(a.image.cols, 0, b.image.cols, b.image.rows)));
  const cv::Point2f shift(static_cast<float>(a.image.cols), 0.f);
  // Outliers first, so inliers stay visible on top.
  for (int pass = 0; pass < 2; ++pass)
    for (const common::FeatureMatch& m : *matches) {
      const bool inlier = inliers.count({m.query, m.train}) > 0;
      if (inlier != (pass == 1)) continue;
      const Eigen::Vector2f& pa = a.features[m.query].px;
      const Eigen::Vector2f& pb = b.features[m.train].px;
      const cv::Scalar& colour = inlier ? kInlier : kOutlier;
      const cv::Point2f qa(pa.x(), pa.y()), qb = cv::Point2f(pb.x(), pb.y()) + shift;
      cv::line(canvas, qa, qb, colour, 1, cv::LINE_AA);
      cv::circle(canvas, qa, 3, colour, 1, cv::LINE_AA);
      cv::circle(canvas, qb, 3, colour, 1, cv::LINE_AA);
    }
  std::string text = a.id.ToString() + " -> " + b.id.ToString() + ": " +
                     std::to_string(out.matches) + " matches, ";
  if (out.ransac_ok) {
    text += std::to_string(out.inliers) + " RANSAC Sim(3) inliers (green), " +
            std::to_string(out.matches - out.inliers) + " outliers (red)" +
            Format(", scale %.3f, rms %.3f", out.b_from_a.scale, sim3->rms_relative_error);
  } else {
    text += "no Sim(3): " + out.ransac_message + " (all red)";
  }
  out.image = Caption(canvas, text);
  return out;
}

}  // namespace dslam::tools
