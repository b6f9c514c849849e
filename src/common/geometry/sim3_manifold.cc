#include "common/geometry/sim3_manifold.h"

#include <cmath>

#include <ceres/product_manifold.h>

namespace dslam::common {

Sim3Params ToParams(const Sim3d& s) {
  return {s.rotation.x(),    s.rotation.y(),    s.rotation.z(),    s.rotation.w(),
          s.translation.x(), s.translation.y(), s.translation.z(), std::log(s.scale)};
}

Sim3d FromParams(const double* p) {
  return Sim3d(Eigen::Quaterniond(p[3], p[0], p[1], p[2]), Eigen::Vector3d(p[4], p[5], p[6]),
               std::exp(p[7]));
}

ceres::Manifold* NewSim3Manifold() {
  return new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<4>>(
      ceres::EigenQuaternionManifold(), ceres::EuclideanManifold<4>());
}

}  // namespace dslam::common
