#include "common/geometry/umeyama.h"

#include <Eigen/Geometry>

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

}  // namespace dslam::common
