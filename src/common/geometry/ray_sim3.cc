#include "common/geometry/ray_sim3.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Cholesky>

#include "common/core/percentile.h"

namespace dslam::common {
namespace {

struct Prepared {
  Eigen::Vector3d in_kf_a, in_kf_b;
  Eigen::Vector3d in_map_b;
  Sim3d kf_a_from_map_a, map_b_from_kf_b;
  double sigma_a = 0, sigma_b = 0;
  double bearing_a = 0, bearing_b = 0;
  Eigen::Matrix3d whitening = Eigen::Matrix3d::Identity();  // L^-1 of the error's covariance
  Eigen::Matrix3d kf_a_linear = Eigen::Matrix3d::Identity();  // s R of kf_a_from_map_a
  Eigen::Matrix3d whitened_linear = Eigen::Matrix3d::Identity();  // whitening * kf_a_linear
};

// sigma^2 u u^T along the ray u to x, (range * sigma_bearing)^2 across it.
Eigen::Matrix3d RayCovariance(const Eigen::Vector3d& x, double sigma_depth, double sigma_bearing) {
  const double range = x.norm();
  const Eigen::Vector3d u = x / range;
  const Eigen::Matrix3d along = u * u.transpose();
  const double across = range * sigma_bearing;
  return sigma_depth * sigma_depth * along + across * across * (Eigen::Matrix3d::Identity() - along);
}

// Unknown deviations of one side take the median relative one; a floor keeps every one at
// least min_fraction of it. False when the side has no known deviation.
bool FillSigmas(std::vector<Prepared>* pairs, bool side_a, double min_fraction) {
  std::vector<double> relative;
  for (const Prepared& p : *pairs) {
    const double s = side_a ? p.sigma_a : p.sigma_b;
    if (s > 0) relative.push_back(s / (side_a ? p.in_kf_a : p.in_kf_b).norm());
  }
  if (relative.empty()) return false;
  const double median = Percentile(std::move(relative), 0.5);
  for (Prepared& p : *pairs) {
    double& s = side_a ? p.sigma_a : p.sigma_b;
    const double range = (side_a ? p.in_kf_a : p.in_kf_b).norm();
    s = std::max(s > 0 ? s : median * range, min_fraction * median * range);
  }
  return true;
}

// The covariance of each pair's error in keyframe a under map_a_from_map_b: keyframe a's
// point's, plus keyframe b's point's carried into keyframe a.
void Whiten(std::vector<Prepared>* pairs, const Sim3d& a_from_b) {
  for (Prepared& p : *pairs) {
    const Sim3d kf_a_from_kf_b = p.kf_a_from_map_a * a_from_b * p.map_b_from_kf_b;
    const Eigen::Matrix3d r = kf_a_from_kf_b.rotation.toRotationMatrix();
    const double s = kf_a_from_kf_b.scale;
    const Eigen::Matrix3d c = RayCovariance(p.in_kf_a, p.sigma_a, p.bearing_a) +
                              s * s * r * RayCovariance(p.in_kf_b, p.sigma_b, p.bearing_b) * r.transpose();
    p.whitening = Eigen::LLT<Eigen::Matrix3d>(c).matrixL().solve(Eigen::Matrix3d::Identity());
    p.whitened_linear = p.whitening * p.kf_a_linear;
  }
}

// Whitened errors, rows 3i..3i+2 for pair i.
void Errors(const std::vector<Prepared>& pairs, const Sim3d& a_from_b, Eigen::VectorXd* r) {
  r->resize(3 * static_cast<Eigen::Index>(pairs.size()));
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Prepared& p = pairs[i];
    r->segment<3>(3 * i) = p.whitening * (p.kf_a_from_map_a * (a_from_b * p.in_map_b) - p.in_kf_a);
  }
}

double Threshold(const Eigen::VectorXd& r, double factor) {
  std::vector<double> norms(r.size() / 3);
  for (size_t i = 0; i < norms.size(); ++i) norms[i] = r.segment<3>(3 * i).norm();
  return std::max(factor * Percentile(std::move(norms), 0.5), 1e-12);
}

double Cost(const Eigen::VectorXd& r, double k) {
  double cost = 0.0;
  for (Eigen::Index i = 0; i < r.size() / 3; ++i) {
    const double e = r.segment<3>(3 * i).norm();
    cost += e <= k ? 0.5 * e * e : k * (e - 0.5 * k);
  }
  return cost;
}

}  // namespace

Result<Sim3d> RefineSim3OnRays(const std::vector<RayPointPair>& pairs, const Sim3d& initial,
                               const RayRefineOptions& options) {
  std::vector<Prepared> prepared;
  prepared.reserve(pairs.size());
  for (const RayPointPair& p : pairs) {
    if (!(p.in_kf_a.z() > 0) || !(p.in_kf_b.z() > 0)) continue;
    Prepared q;
    q.in_kf_a = p.in_kf_a;
    q.in_kf_b = p.in_kf_b;
    q.in_map_b = p.map_b_from_kf_b * p.in_kf_b;
    q.kf_a_from_map_a = p.map_a_from_kf_a.Inverse();
    q.kf_a_linear = q.kf_a_from_map_a.scale * q.kf_a_from_map_a.rotation.toRotationMatrix();
    q.map_b_from_kf_b = p.map_b_from_kf_b;
    q.sigma_a = p.sigma_a;
    q.sigma_b = p.sigma_b;
    q.bearing_a = p.bearing_a > 0 ? p.bearing_a : options.sigma_bearing;
    q.bearing_b = p.bearing_b > 0 ? p.bearing_b : options.sigma_bearing;
    prepared.push_back(q);
  }
  if (prepared.size() < 4) return Status::Error("ray refinement: needs at least 4 points in front of both keyframes");
  if (!FillSigmas(&prepared, true, options.min_sigma_fraction) ||
      !FillSigmas(&prepared, false, options.min_sigma_fraction))
    return Status::Error("ray refinement: no depth deviation known on one side");

  Sim3d estimate = initial;
  Eigen::VectorXd r, r_trial;
  double lambda = 1e-3;
  for (int it = 0; it < options.iterations; ++it) {
    // Each step holds the covariances and the Huber threshold of its starting point.
    Whiten(&prepared, estimate);
    Errors(prepared, estimate, &r);
    const double k = Threshold(r, options.huber_factor);
    const double cost = Cost(r, k);
    // Each error is W (M (T y_b) + c - p_a), M and c keyframe a's inverse pose; under a
    // perturbation exp(delta) T (delta = translation v, rotation w, log-scale sigma), T y_b
    // = x moves by v + w x x + sigma x: d error / d delta = W M [I | -[x]_x | x].
    Matrix7d h = Matrix7d::Zero();
    Vector7d g = Vector7d::Zero();
    for (size_t i = 0; i < prepared.size(); ++i) {
      const Prepared& p = prepared[i];
      const Eigen::Vector3d e = r.segment<3>(3 * i);
      const double n = e.norm();
      const double w = n <= k ? 1.0 : k / n;  // iteratively reweighted Huber
      const Eigen::Vector3d x = estimate * p.in_map_b;
      Eigen::Matrix<double, 3, 7> d_x;
      d_x << Eigen::Matrix3d::Identity(), -Hat(x), x;
      const Eigen::Matrix<double, 3, 7> ji = p.whitened_linear * d_x;
      h.noalias() += w * ji.transpose() * ji;
      g.noalias() += w * ji.transpose() * e;
    }
    bool improved = false, converged = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      Matrix7d damped = h;
      damped.diagonal() += lambda * h.diagonal().cwiseMax(1e-12);
      const Vector7d step = damped.ldlt().solve(-g);
      if (!step.allFinite()) break;
      const Sim3d trial = Sim3d::Exp(step) * estimate;
      Errors(prepared, trial, &r_trial);
      const double trial_cost = Cost(r_trial, k);
      if (trial.IsFinite() && trial_cost < cost) {
        estimate = trial;
        lambda = std::max(lambda / 10, 1e-9);
        improved = true;
        converged = cost - trial_cost < 1e-6 * cost;  // a part in a million: done
      } else {
        lambda *= 10;
      }
    }
    if (!improved || converged) break;
  }
  return estimate;
}

}  // namespace dslam::common
