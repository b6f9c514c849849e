#include "enode/window/depth_change.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "common/core/percentile.h"

namespace dslam::enode {

DepthChange DepthChange::Median(const std::vector<WindowPoint>& points) {
  std::vector<double> r;
  for (const WindowPoint& p : points)
    if (p.refined) r.push_back(p.refined_inv_depth / p.inv_depth);
  DepthChange m;
  if (!r.empty()) {
    m.median_ = common::Percentile(r, 0.5);
    m.c_[0] = std::log(m.median_);
  }
  return m;
}

DepthChange DepthChange::Fit(const std::vector<WindowPoint>& points, int width, int height,
                             const DepthChangeOptions& options) {
  DepthChange m = Median(points);
  if (!options.Check()) return m;
  m.cx_ = 0.5 * width;
  m.cy_ = 0.5 * height;
  m.sx_ = std::max(1.0, 0.5 * width);
  m.sy_ = std::max(1.0, 0.5 * height);
  std::vector<double> change, log_d;
  std::vector<const WindowPoint*> used;
  for (const WindowPoint& p : points)
    if (p.refined && p.inv_depth > 0 && p.refined_inv_depth > 0) {
      change.push_back(std::log(p.refined_inv_depth / p.inv_depth));
      log_d.push_back(std::log(p.inv_depth));
      used.push_back(&p);
    }
  if (static_cast<int>(change.size()) < options.min_points) return m;
  const double med = common::Percentile(change, 0.5);
  std::vector<double> dev(change.size());
  for (size_t i = 0; i < change.size(); ++i) dev[i] = std::abs(change[i] - med);
  const double mad = std::max(1.4826 * common::Percentile(dev, 0.5), options.min_mad);
  m.log_d_median_ = common::Percentile(log_d, 0.5);
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  int n = 0;
  for (size_t i = 0; i < change.size(); ++i) {
    if (std::abs(change[i] - med) > options.outlier_mads * mad) continue;
    const WindowPoint& p = *used[i];
    const double w = p.refined_variance > 0
                         ? p.refined_inv_depth * p.refined_inv_depth / p.refined_variance
                         : 1.0;
    const Eigen::Vector4d f(1.0, (p.x - m.cx_) / m.sx_, (p.y - m.cy_) / m.sy_,
                            log_d[i] - m.log_d_median_);
    a += w * f * f.transpose();
    b += w * change[i] * f;
    ++n;
  }
  if (n < options.min_points) return m;
  const double slope_information = 1.0 / (options.slope_sigma * options.slope_sigma);
  for (int k = 1; k < 4; ++k) a(k, k) += slope_information;
  const Eigen::Vector4d c = a.ldlt().solve(b);
  if (!c.allFinite()) return m;
  for (int k = 0; k < 4; ++k) m.c_[k] = c[k];
  m.centre_ = std::exp(m.c_[0]);
  m.fitted_ = true;
  return m;
}

double DepthChange::At(double x, double y, double d) const {
  if (!fitted_) return median_;
  if (!(d > 0)) return centre_;
  return std::exp(c_[0] + c_[1] * (x - cx_) / sx_ + c_[2] * (y - cy_) / sy_ +
                  c_[3] * (std::log(d) - log_d_median_));
}

}  // namespace dslam::enode
