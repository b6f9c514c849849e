#include "enode/constraint_search/edge_information.h"

#include <algorithm>

#include <glog/logging.h>

namespace dslam::enode {

common::Matrix7d InformationFromInliers(const common::Sim3d& b_from_a,
                                        const std::vector<Eigen::Vector3d>& inliers_a,
                                        const std::vector<Eigen::Vector3d>& inliers_b,
                                        double rms_relative_error, double min_relative_sigma,
                                        double scale) {
  CHECK_EQ(inliers_a.size(), inliers_b.size());
  const double k = std::max(rms_relative_error, min_relative_sigma);
  const double s2 = b_from_a.scale * b_from_a.scale;
  common::Matrix7d h = common::Matrix7d::Zero();
  for (size_t i = 0; i < inliers_a.size(); ++i) {
    const Eigen::Vector3d& a = inliers_a[i];
    // exp(delta) * a ~ a + v + w x a + sigma a; the rotation s R is an isometry up to s.
    Eigen::Matrix<double, 3, 7> m;
    m.leftCols<3>().setIdentity();
    m.block<3, 3>(0, 3) << 0, a.z(), -a.y(), -a.z(), 0, a.x(), a.y(), -a.x(), 0;
    m.col(6) = a;
    const double sigma2 = std::max(k * k * inliers_b[i].squaredNorm(), 1e-18);
    h += (s2 / sigma2) * m.transpose() * m;
  }
  h *= scale;
  h = 0.5 * (h + h.transpose());
  h += 1e-9 * std::max(h.trace(), 1.0) * common::Matrix7d::Identity();
  return h;
}

}  // namespace dslam::enode
