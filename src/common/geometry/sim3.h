// Similarity transform (Sim(3)): x_in_b = b_from_a * x_in_a = s * R * x + t.
// Monocular maps are known up to scale, so keyframe poses and edges between them are Sim(3).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/geometry/rigid3.h"

namespace dslam::common {

using Vector7d = Eigen::Matrix<double, 7, 1>;
using Matrix7d = Eigen::Matrix<double, 7, 7>;

struct Sim3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Sim3d() = default;
  Sim3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t, double s)
      : rotation(r.normalized()), translation(t), scale(s) {}
  explicit Sim3d(const Rigid3d& rigid) : Sim3d(rigid.rotation, rigid.translation, 1.0) {}

  // From a 4x4 [sR t; 0 1] matrix (the scale is the cube root of det(sR)).
  static Sim3d FromMatrix(const Eigen::Matrix4d& m);
  Eigen::Matrix4d ToMatrix() const;
  Rigid3d ToRigid() const { return Rigid3d(rotation, translation); }

  Sim3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation.conjugate();
    return Sim3d(r_inv, -(r_inv * translation) / scale, 1.0 / scale);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
  Sim3d operator*(const Sim3d& b) const {
    return Sim3d(rotation * b.rotation, scale * (rotation * b.translation) + translation,
                 scale * b.scale);
  }

  // Tangent vector ordered (translation part v, rotation part w, log-scale sigma).
  static Sim3d Exp(const Vector7d& v_w_sigma);
  Vector7d Log() const;

  bool IsFinite() const {
    return rotation.coeffs().allFinite() && translation.allFinite() && std::isfinite(scale) &&
           scale > 0.0;
  }
};

// Rotation angle (radians) of a rotation quaternion.
double RotationAngle(const Eigen::Quaterniond& q);

// The cross-product matrix: Hat(w) * x = w x x.
Eigen::Matrix3d Hat(const Eigen::Vector3d& w);

}  // namespace dslam::common
