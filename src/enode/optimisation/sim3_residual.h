// Internal to dslam_optimisation: the Sim(3) logarithm written for any scalar (double or
// ceres::Jet) and the pose-graph edge cost. Poses are 8-parameter blocks
// [qx qy qz qw tx ty tz log_s] (common/geometry/sim3_manifold.h).
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/geometry/sim3.h"

namespace dslam::enode::internal {

template <typename T>
Eigen::Matrix<T, 3, 3> Hat(const Eigen::Matrix<T, 3, 1>& w) {
  Eigen::Matrix<T, 3, 3> m;
  m << T(0), -w.z(), w.y(), w.z(), T(0), -w.x(), -w.y(), w.x(), T(0);
  return m;
}

// Rotation vector of a unit quaternion (x, y, z, w); series near the identity so that Jets
// keep finite derivatives there.
template <typename T>
Eigen::Matrix<T, 3, 1> LogSO3(const Eigen::Quaternion<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  Eigen::Quaternion<T> q = q_in;
  if (q.w() < T(0)) q.coeffs() = -q.coeffs();
  const T sin_half_sq = q.vec().squaredNorm();
  if (sin_half_sq < T(1e-16)) return T(2) * q.vec() / q.w();
  const T sin_half = sqrt(sin_half_sq);
  const T theta = T(2) * atan2(sin_half, q.w());
  return theta / sin_half * q.vec();
}

// W(w, sigma) with t = W v (see common/geometry/lie.cc), for the scalar T.
template <typename T>
Eigen::Matrix<T, 3, 3> MatrixW(const Eigen::Matrix<T, 3, 1>& w, const T& sigma) {
  using std::abs;
  using std::cos;
  using std::exp;
  using std::sin;
  using std::sqrt;
  const T theta_sq = w.squaredNorm();
  const T e = exp(sigma);
  const bool small_sigma = abs(sigma) < T(1e-4);
  const T a0 = small_sigma ? T(1) + sigma / T(2) + sigma * sigma / T(6) +
                                 sigma * sigma * sigma / T(24)
                           : (e - T(1)) / sigma;
  T b1, b2;
  if (theta_sq < T(1e-12)) {
    if (small_sigma) {
      b1 = T(0.5) + sigma / T(3) + sigma * sigma / T(8);
      b2 = T(1.0 / 6.0) + sigma / T(8) + sigma * sigma / T(20);
    } else {
      b1 = (e * (sigma - T(1)) + T(1)) / (sigma * sigma);
      b2 = (e * (sigma * sigma - T(2) * sigma + T(2)) - T(2)) / (T(2) * sigma * sigma * sigma);
    }
  } else {
    // z = (exp(sigma + i theta) - 1) / (sigma + i theta), written out in real arithmetic.
    const T theta = sqrt(theta_sq);
    const T re_num = e * cos(theta) - T(1);
    const T im_num = e * sin(theta);
    const T den = sigma * sigma + theta_sq;
    const T re = (re_num * sigma + im_num * theta) / den;
    const T im = (im_num * sigma - re_num * theta) / den;
    b1 = im / theta;
    b2 = (a0 - re) / theta_sq;
  }
  const Eigen::Matrix<T, 3, 3> k = Hat(w);
  return a0 * Eigen::Matrix<T, 3, 3>::Identity() + b1 * k + b2 * k * k;
}

// log of the Sim(3) (q, t, log_s): (v, w, sigma), as common::Sim3d::Log.
template <typename T>
Eigen::Matrix<T, 7, 1> LogSim3(const Eigen::Quaternion<T>& q, const Eigen::Matrix<T, 3, 1>& t,
                               const T& log_s) {
  Eigen::Matrix<T, 7, 1> out;
  const Eigen::Matrix<T, 3, 1> w = LogSO3(q);
  out.template head<3>() = MatrixW(w, log_s).inverse() * t;
  out.template segment<3>(3) = w;
  out(6) = log_s;
  return out;
}

// Edge i -> j measuring kf_i_from_kf_j:
//   r = sqrt_info * log( measured^-1 * pose_i^-1 * pose_j ),  pose = map_from_kf.
class Sim3EdgeCost {
 public:
  Sim3EdgeCost(const common::Sim3d& measured_i_from_j, const common::Matrix7d& sqrt_information)
      : measured_inv_(measured_i_from_j.Inverse()), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* residual) const {
    using std::exp;
    const Eigen::Quaternion<T> q_i(pose_i[3], pose_i[0], pose_i[1], pose_i[2]);
    const Eigen::Quaternion<T> q_j(pose_j[3], pose_j[0], pose_j[1], pose_j[2]);
    const Eigen::Matrix<T, 3, 1> t_i(pose_i[4], pose_i[5], pose_i[6]);
    const Eigen::Matrix<T, 3, 1> t_j(pose_j[4], pose_j[5], pose_j[6]);
    const T log_s_i = pose_i[7];
    const T log_s_j = pose_j[7];

    // i_from_j = pose_i^-1 * pose_j.
    const Eigen::Quaternion<T> q_i_inv = q_i.conjugate();
    const Eigen::Quaternion<T> q_ij = q_i_inv * q_j;
    const Eigen::Matrix<T, 3, 1> t_ij = exp(-log_s_i) * (q_i_inv * (t_j - t_i));
    const T log_s_ij = log_s_j - log_s_i;

    // error = measured^-1 * i_from_j.
    const Eigen::Quaternion<T> q_m = measured_inv_.rotation.cast<T>();
    const Eigen::Quaternion<T> q_e = q_m * q_ij;
    const Eigen::Matrix<T, 3, 1> t_e =
        T(measured_inv_.scale) * (q_m * t_ij) + measured_inv_.translation.cast<T>();
    const T log_s_e = T(std::log(measured_inv_.scale)) + log_s_ij;

    Eigen::Map<Eigen::Matrix<T, 7, 1>> r(residual);
    r = sqrt_information_.cast<T>() * LogSim3(q_e.normalized(), t_e, log_s_e);
    return true;
  }

 private:
  common::Sim3d measured_inv_;
  common::Matrix7d sqrt_information_;
};

}  // namespace dslam::enode::internal
