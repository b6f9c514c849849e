// Rigid transform (SE(3)): x_in_b = b_from_a * x_in_a = R * x + t.
// Naming rule: a transform is called by what it maps, e.g. cam_from_world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dslam::common {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t)
      : rotation(r.normalized()), translation(t) {}

  static Rigid3d FromMatrix(const Eigen::Matrix4d& m) {
    return Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())),
                   m.topRightCorner<3, 1>());
  }
  Eigen::Matrix4d ToMatrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
    m.topRightCorner<3, 1>() = translation;
    return m;
  }
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const { return ToMatrix().topRows<3>(); }

  Rigid3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation.conjugate();
    return Rigid3d(r_inv, -(r_inv * translation));
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3d operator*(const Rigid3d& b) const {
    return Rigid3d(rotation * b.rotation, rotation * b.translation + translation);
  }

  // Tangent vector ordered (translation part v, rotation part w).
  static Rigid3d Exp(const Eigen::Matrix<double, 6, 1>& v_w);
  Eigen::Matrix<double, 6, 1> Log() const;
};

}  // namespace dslam::common
