#include "common/geometry/umeyama.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace dslam::common {

Result<Sim3d> AlignUmeyama(const std::vector<Eigen::Vector3d>& src,
                           const std::vector<Eigen::Vector3d>& dst, bool estimate_scale) {
  if (src.size() != dst.size()) return Status::Error("alignment: point sets differ in size");
  if (src.size() < 3) return Status::Error("alignment: needs at least 3 point pairs");
  Eigen::Matrix3Xd a(3, src.size());
  Eigen::Matrix3Xd b(3, dst.size());
  for (size_t i = 0; i < src.size(); ++i) {
    a.col(i) = src[i];
    b.col(i) = dst[i];
  }
  const Eigen::Vector3d mean_a = a.rowwise().mean();
  if ((a.colwise() - mean_a).squaredNorm() < 1e-18)
    return Status::Error("alignment: source points are all at one place");
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, estimate_scale);
  if (!m.allFinite()) return Status::Error("alignment: degenerate point configuration");
  return Sim3d::FromMatrix(m);
}

Result<Sim3d> AlignUmeyamaWeighted(const std::vector<Eigen::Vector3d>& src,
                                   const std::vector<Eigen::Vector3d>& dst,
                                   const std::vector<double>& weights, bool estimate_scale) {
  if (src.size() != dst.size() || src.size() != weights.size())
    return Status::Error("alignment: point sets and weights differ in size");
  double total = 0.0;
  int used = 0;
  for (double w : weights) {
    if (!(w >= 0.0) || !std::isfinite(w)) return Status::Error("alignment: weights must be finite and >= 0");
    total += w;
    used += w > 0.0;
  }
  if (used < 3 || !(total > 0.0)) return Status::Error("alignment: needs at least 3 weighted point pairs");
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    mean_a += weights[i] * src[i];
    mean_b += weights[i] * dst[i];
  }
  mean_a /= total;
  mean_b /= total;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // sum w (b - mean_b)(a - mean_a)^T / total
  double var_a = 0.0;
  for (size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector3d da = src[i] - mean_a, db = dst[i] - mean_b;
    cov += weights[i] * db * da.transpose();
    var_a += weights[i] * da.squaredNorm();
  }
  cov /= total;
  var_a /= total;
  if (var_a < 1e-18) return Status::Error("alignment: source points are all at one place");
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign(2) = -1.0;
  const Eigen::Matrix3d r = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  const double scale = estimate_scale ? svd.singularValues().dot(sign) / var_a : 1.0;
  if (!r.allFinite() || !(scale > 0.0) || !std::isfinite(scale))
    return Status::Error("alignment: degenerate point configuration");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * r;
  m.topRightCorner<3, 1>() = mean_b - scale * r * mean_a;
  return Sim3d::FromMatrix(m);
}

}  // namespace dslam::common
