// Exponential and logarithm maps of SE(3) and Sim(3).
//
// Both share the matrix W that maps the tangent translation v to the translation t = W v:
//   W = integral_0^1 exp(sigma tau) R(tau w) dtau = a0 I + b1 [w]x + b2 [w]x^2,
// with sigma = 0 for SE(3). The integrals are evaluated through the complex number
// z = (exp(sigma + i theta) - 1) / (sigma + i theta), whose real and imaginary parts are the
// cosine and sine integrals, and by Taylor series near zero.
#include <cmath>
#include <complex>

#include "common/geometry/rigid3.h"
#include "common/geometry/sim3.h"

namespace dslam::common {

Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

namespace {

// (exp(u) - 1) / u for complex u, stable near 0.
std::complex<double> ExpM1Over(std::complex<double> u) {
  if (std::abs(u) < 1e-4) return 1.0 + u / 2.0 + u * u / 6.0 + u * u * u / 24.0;
  return (std::exp(u) - 1.0) / u;
}

Eigen::Matrix3d MatrixW(const Eigen::Vector3d& w, double sigma) {
  const double theta = w.norm();
  const double a0 = ExpM1Over({sigma, 0.0}).real();
  double b1 = 0.0;  // coefficient of [w]x
  double b2 = 0.0;  // coefficient of [w]x^2
  if (theta < 1e-6) {
    // integral tau e^{sigma tau} and integral tau^2/2 e^{sigma tau}, by series in sigma.
    if (std::abs(sigma) < 1e-4) {
      b1 = 0.5 + sigma / 3.0 + sigma * sigma / 8.0;
      b2 = 1.0 / 6.0 + sigma / 8.0 + sigma * sigma / 20.0;
    } else {
      const double e = std::exp(sigma);
      b1 = (e * (sigma - 1.0) + 1.0) / (sigma * sigma);
      b2 = (e * (sigma * sigma - 2.0 * sigma + 2.0) - 2.0) / (2.0 * sigma * sigma * sigma);
    }
  } else {
    const std::complex<double> z = ExpM1Over({sigma, theta});
    const double int_sin = z.imag();
    const double int_cos = z.real();
    b1 = int_sin / theta;
    b2 = (a0 - int_cos) / (theta * theta);
  }
  const Eigen::Matrix3d k = Hat(w);
  return a0 * Eigen::Matrix3d::Identity() + b1 * k + b2 * k * k;
}

Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(theta, w / theta));
}

Eigen::Vector3d LogSO3(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double sin_half = q.vec().norm();
  if (sin_half < 1e-12) return 2.0 * q.vec();
  const double theta = 2.0 * std::atan2(sin_half, q.w());
  return theta * q.vec() / sin_half;
}

}  // namespace

double RotationAngle(const Eigen::Quaterniond& q) { return LogSO3(q).norm(); }

Rigid3d Rigid3d::Exp(const Eigen::Matrix<double, 6, 1>& v_w) {
  const Eigen::Vector3d w = v_w.tail<3>();
  return Rigid3d(ExpSO3(w), MatrixW(w, 0.0) * v_w.head<3>());
}

Eigen::Matrix<double, 6, 1> Rigid3d::Log() const {
  const Eigen::Vector3d w = LogSO3(rotation);
  Eigen::Matrix<double, 6, 1> out;
  out.head<3>() = MatrixW(w, 0.0).lu().solve(translation);
  out.tail<3>() = w;
  return out;
}

Sim3d Sim3d::Exp(const Vector7d& v_w_sigma) {
  const Eigen::Vector3d w = v_w_sigma.segment<3>(3);
  const double sigma = v_w_sigma(6);
  return Sim3d(ExpSO3(w), MatrixW(w, sigma) * v_w_sigma.head<3>(), std::exp(sigma));
}

Vector7d Sim3d::Log() const {
  const Eigen::Vector3d w = LogSO3(rotation);
  const double sigma = std::log(scale);
  Vector7d out;
  out.head<3>() = MatrixW(w, sigma).lu().solve(translation);
  out.segment<3>(3) = w;
  out(6) = sigma;
  return out;
}

Sim3d Sim3d::FromMatrix(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  const double s = std::cbrt(sr.determinant());
  const Eigen::Matrix3d r = sr / s;
  // Project onto SO(3) to remove numerical drift.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d r_clean = svd.matrixU() * svd.matrixV().transpose();
  return Sim3d(Eigen::Quaterniond(r_clean), m.topRightCorner<3, 1>(), s);
}

Eigen::Matrix4d Sim3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

}  // namespace dslam::common
