#include "enode/window/photometric_window.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <Eigen/Cholesky>
#include <ceres/rotation.h>

#include "common/core/logging.h"
#include "common/image/interpolation.h"

namespace dslam::enode {

namespace {

// The residual pattern around a point (DSO's eight pixels, a spread-out cross).
constexpr int kPattern = 8;
constexpr int kPatternDx[kPattern] = {0, -1, 1, -2, 0, 2, -1, 0};
constexpr int kPatternDy[kPattern] = {-2, -1, -1, 0, 0, 0, 1, 2};
constexpr int kPatternRadius = 2;

Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& w) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(w.data(), r.data());  // column-major, as Eigen stores it
  return r;
}

// A keyframe's state in the solve: camera-to-window pose, brightness (a = exp(la)).
// Updates are left-multiplicative: R <- Exp(dw) R, t <- t + dv.
struct KeyframeState {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  double la = 0.0, b = 0.0;
};

// Keyframe parameters in the reduced system: (dv, dw, dla, db).
constexpr int kKfParams = 8;

// One pixel of a point's pattern in one target: residual and its derivatives.
struct PixelJacobian {
  double r = 0.0;
  Eigen::Matrix<double, 1, kKfParams> host, target;  // d r / d host and target parameters
  double depth = 0.0;                               // d r / d inverse depth
  bool valid = false;
};

// A point seen in one target keyframe.
struct Observation {
  int point = 0;   // index into the solve's point list
  int target = 0;  // keyframe index
};

struct SolvePoint {
  int host = 0, index = 0;  // keyframe and its point
  Eigen::Vector3d rays[kPattern];
  double host_intensity[kPattern];
  double prior = 0.0, prior_information = 0.0;
  double d = 0.0;
};

// The pattern of `pt` seen in a target, with jacobians when `jac` is set. With Y the
// target-frame point times the inverse depth d: Y = R_t^T (s_h R_h ray + d (t_h - t_t));
// per pixel the residual is (I_t(pi(Y)) - exp(la_h - la_t) I_h - (b_h - b_t) exp(-la_t)) / sigma.
void EvaluatePattern(const common::PinholeCamera& cam, const common::ImageLevel& target_level,
                     const KeyframeState& host, const KeyframeState& target, double host_scale,
                     const SolvePoint& pt, double d, double inv_sigma, double border,
                     const common::Vignette* vignette, PixelJacobian (&out)[kPattern], bool jac) {
  const Eigen::Matrix3d r_t_inv = target.rotation.transpose();
  const Eigen::Vector3d baseline = host.translation - target.translation;
  const double gain = std::exp(host.la - target.la), inv_a_t = std::exp(-target.la);
  const double offset = (host.b - target.b) * inv_a_t;
  const double max_u = target_level.width - 1.0 - border, max_v = target_level.height - 1.0 - border;
  for (int j = 0; j < kPattern; ++j) {
    PixelJacobian& o = out[j];
    const Eigen::Vector3d x_h = host.rotation * pt.rays[j];  // R_h ray
    const Eigen::Vector3d p = host_scale * x_h + d * baseline;
    const Eigen::Vector3d y = r_t_inv * p;
    o.valid = false;
    o.r = 0.0;
    if (!(y.z() > 1e-9)) continue;
    const double iz = 1.0 / y.z();
    const double u = cam.fx * y.x() * iz + cam.cx, v = cam.fy * y.y() * iz + cam.cy;
    if (!(u >= border && v >= border && u < max_u && v < max_v)) continue;
    common::Texel tex = common::InterpolateBilinear(
        target_level.texels.data(), target_level.width, static_cast<float>(u), static_cast<float>(v));
    if (vignette) {  // the fall-off's own gradient is left out (smooth against the edges)
      const float w = vignette->InverseAtPixel(static_cast<float>(u), static_cast<float>(v));
      tex.intensity *= w;
      tex.gx *= w;
      tex.gy *= w;
    }
    const double predicted = gain * pt.host_intensity[j] + offset;
    o.r = (tex.intensity - predicted) * inv_sigma;
    o.valid = true;
    if (!jac) continue;
    const double gu = tex.gx * cam.fx * iz * inv_sigma, gv = tex.gy * cam.fy * iz * inv_sigma;
    const Eigen::RowVector3d g_y(gu, gv, -(gu * y.x() + gv * y.y()) * iz);  // dr/dY
    const Eigen::RowVector3d a = g_y * r_t_inv;                             // dr/dP
    // Host: dP/dv_h = d, dP/dw_h = -s_h [x_h]x; target: dY/dv_t = -d R_t^T,
    // dY/dw_t = R_t^T [P]x.
    o.host.head<3>() = d * a;
    o.host.segment<3>(3) = -host_scale * a.cross(x_h.transpose());
    o.target.head<3>() = -d * a;
    o.target.segment<3>(3) = a.cross(p.transpose());
    o.depth = a.dot(baseline.transpose());
    o.host(6) = -gain * pt.host_intensity[j] * inv_sigma;
    o.host(7) = -inv_a_t * inv_sigma;
    o.target(6) = predicted * inv_sigma;
    o.target(7) = inv_a_t * inv_sigma;
  }
}

double Huber(double r, double k, double* weight) {
  const double a = std::abs(r);
  if (a <= k) {
    *weight = 1.0;
    return r * r;
  }
  *weight = k / a;
  return 2.0 * k * a - k * k;
}

// Projects the pattern of a point with the start poses; false when any pixel falls outside
// the target's border or behind it.
bool PatternInside(const common::PinholeCamera& cam, const KeyframeState& host, double host_scale,
                   const KeyframeState& target, const Eigen::Vector3d (&rays)[kPattern], double d,
                   int width, int height, double border) {
  const Eigen::Matrix3d m = target.rotation.transpose() * host.rotation;
  const Eigen::Vector3d e = target.rotation.transpose() * (host.translation - target.translation);
  for (int j = 0; j < kPattern; ++j) {
    const Eigen::Vector3d y = host_scale * (m * rays[j]) + d * e;
    if (y.z() <= 1e-9) return false;
    const double u = cam.fx * y.x() / y.z() + cam.cx, v = cam.fy * y.y() / y.z() + cam.cy;
    if (!(u >= border && v >= border && u < width - 1.0 - border && v < height - 1.0 - border))
      return false;
  }
  return true;
}

}  // namespace

std::vector<WindowPoint> SelectWindowPoints(const common::ImagePyramid& pyramid,
                                            const std::vector<float>& inv_depth,
                                            const std::vector<float>& variance,
                                            const WindowOptions& options) {
  const common::ImageLevel& img = pyramid.level(0);
  const int w = img.width, h = img.height;
  std::vector<WindowPoint> points;
  if (static_cast<int>(inv_depth.size()) != w * h || variance.size() != inv_depth.size())
    return points;
  const int cell = std::max(
      4, static_cast<int>(std::lround(std::sqrt(static_cast<double>(w) * h / options.points_per_keyframe))));
  const int margin = kPatternRadius + 1;
  for (int y0 = margin; y0 < h - margin; y0 += cell) {
    for (int x0 = margin; x0 < w - margin; x0 += cell) {
      int best = -1;
      float best_g = 0.f;
      for (int y = y0; y < std::min(y0 + cell, h - margin); ++y) {
        for (int x = x0; x < std::min(x0 + cell, w - margin); ++x) {
          const int i = y * w + x;
          const float d = inv_depth[i], var = variance[i];
          if (!(d > 0.f && var > 0.f) || std::sqrt(var) > options.max_relative_sigma * d) continue;
          if (img.gradient_sq[i] > best_g) {
            best_g = img.gradient_sq[i];
            best = i;
          }
        }
      }
      if (best < 0) continue;
      WindowPoint p;
      p.x = best % w;
      p.y = best / w;
      p.inv_depth = inv_depth[best];
      p.variance = variance[best];
      points.push_back(p);
    }
  }
  return points;
}

Eigen::Matrix<double, 6, 6> RelativePoseInformation(const WindowKeyframe& anchor,
                                                    const WindowKeyframe& other) {
  // With the anchor fixed, a change (dv, dw) of other's pose moves anchor_from_other by a
  // right perturbation (rho, phi) = (R_o^T dv / s_o, R_o^T dw), s_o the Sim(3) scale of
  // other relative to the window (the edge's translation is in the anchor's units, its
  // right perturbation in other's).
  (void)anchor;
  const Eigen::Matrix3d rt = other.world_from_kf.rotation.toRotationMatrix().transpose();
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  a.topLeftCorner<3, 3>() = rt / other.scale;
  a.bottomRightCorner<3, 3>() = rt;
  const Eigen::Matrix<double, 6, 6> cov = a * other.pose_covariance * a.transpose();
  const Eigen::Matrix<double, 6, 6> sym = 0.5 * (cov + cov.transpose());
  return sym.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
}

WindowSummary OptimiseWindow(const common::PinholeCamera& camera,
                             std::vector<WindowKeyframe>* keyframes, const WindowOptions& options,
                             const common::Vignette* vignette) {
  if (vignette && vignette->identity()) vignette = nullptr;
  CHECK(options.Check()) << "invalid window options";
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<WindowKeyframe>& kfs = *keyframes;
  const int n = static_cast<int>(kfs.size());
  WindowSummary summary;
  summary.keyframes = n;
  if (n < 2 || std::none_of(kfs.begin(), kfs.end(), [](const WindowKeyframe& k) { return k.fixed; }))
    return summary;

  std::vector<KeyframeState> state(n);
  for (int k = 0; k < n; ++k)
    state[k] = {kfs[k].world_from_kf.rotation.toRotationMatrix(), kfs[k].world_from_kf.translation,
                kfs[k].log_a, kfs[k].b};
  // Column of each free keyframe in the reduced system (-1: fixed).
  std::vector<int> column(n, -1);
  int free_kfs = 0;
  for (int k = 0; k < n; ++k)
    if (!kfs[k].fixed) column[k] = free_kfs++;
  const int dim = kKfParams * free_kfs;

  // Points and their observations (targets where the whole pattern projects inside).
  const double inv_sigma = 1.0 / options.sigma_intensity;
  std::vector<SolvePoint> points;
  std::vector<Observation> observations;
  std::vector<int> first_observation;  // per point, into observations (sorted by point)
  for (int h = 0; h < n; ++h) {
    const common::ImageLevel& host_level = kfs[h].pyramid->level(0);
    for (size_t pi = 0; pi < kfs[h].points.size(); ++pi) {
      WindowPoint& wp = kfs[h].points[pi];
      wp.refined = false;
      wp.observations = 0;
      wp.refined_inv_depth = wp.inv_depth;
      wp.refined_variance = wp.variance;
      if (!(wp.inv_depth > 0.0 && wp.variance > 0.0)) continue;
      SolvePoint sp;
      sp.host = h;
      sp.index = static_cast<int>(pi);
      for (int j = 0; j < kPattern; ++j) {
        const int x = wp.x + kPatternDx[j], y = wp.y + kPatternDy[j];
        sp.rays[j] = Eigen::Vector3d((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1.0);
        sp.host_intensity[j] = host_level.At(x, y) *
                               (vignette ? vignette->InverseAtPixel(static_cast<float>(x), static_cast<float>(y)) : 1.f);
      }
      sp.prior = sp.d = wp.inv_depth;
      sp.prior_information = 1.0 / (wp.variance * options.prior_variance_scale);
      const size_t before = observations.size();
      for (int t = 0; t < n; ++t) {
        if (t == h || (kfs[h].fixed && kfs[t].fixed)) continue;
        if (options.max_target_gap > 0 && std::abs(t - h) > options.max_target_gap) continue;
        // A frame that hosts no points (the new frame) sees only its newest keyframes' points.
        if (options.frame_max_gap > 0 && kfs[t].points.empty() && std::abs(t - h) > options.frame_max_gap)
          continue;
        const common::ImageLevel& target_level = kfs[t].pyramid->level(0);
        if (!PatternInside(camera, state[h], kfs[h].scale, state[t], sp.rays, sp.d,
                           target_level.width, target_level.height, options.border_px))
          continue;
        observations.push_back({static_cast<int>(points.size()), t});
      }
      if (observations.size() == before) continue;
      wp.observations = static_cast<int>(observations.size() - before);
      first_observation.push_back(static_cast<int>(before));
      points.push_back(sp);
    }
  }
  first_observation.push_back(static_cast<int>(observations.size()));
  summary.points = static_cast<int>(points.size());
  summary.residual_blocks = static_cast<int>(observations.size());
  if (points.empty() || dim == 0) return summary;

  const double k_huber = options.huber_k;
  const double inv_var_la = 1.0 / (options.affine_sigma_log_a * options.affine_sigma_log_a);
  const double inv_var_b = 1.0 / (options.affine_sigma_b * options.affine_sigma_b);
  // Total robust cost, and with `build` the normal equations: the reduced (Schur) system
  // over the free keyframes, and each point's H_pp, b_p and coupling H_cp.
  Eigen::MatrixXd s_mat(dim, dim);
  Eigen::VectorXd s_rhs(dim);
  std::vector<double> h_pp(points.size()), b_p(points.size());
  std::vector<Eigen::VectorXd> h_cp(points.size());
  std::vector<double> abs_residuals;
  auto evaluate = [&](const std::vector<KeyframeState>& st, const std::vector<double>& depth,
                      bool build, std::vector<double>* residuals_out) {
    double cost = 0.0;
    if (build) {
      s_mat.setZero();
      s_rhs.setZero();
    }
    PixelJacobian px[kPattern];
    for (size_t i = 0; i < points.size(); ++i) {
      const SolvePoint& sp = points[i];
      const double d = depth[i];
      double hpp = sp.prior_information, bp = sp.prior_information * (d - sp.prior);
      cost += sp.prior_information * (d - sp.prior) * (d - sp.prior);
      if (build) h_cp[i].setZero(dim);
      for (int o = first_observation[i]; o < first_observation[i + 1]; ++o) {
        const int t = observations[o].target, h = sp.host;
        EvaluatePattern(camera, kfs[t].pyramid->level(0), st[h], st[t], kfs[h].scale, sp, d,
                        inv_sigma, options.border_px, vignette, px, build);
        const int ch = column[h], ct = column[t];
        // One Huber weight for the pattern (its residual norm against k * sqrt(pixels)).
        double block_sq = 0.0;
        int block_valid = 0;
        for (const PixelJacobian& q : px)
          if (q.valid) block_sq += q.r * q.r, ++block_valid;
        if (block_valid == 0) continue;
        double w = 1.0;
        cost += Huber(std::sqrt(block_sq), k_huber * std::sqrt(static_cast<double>(block_valid)), &w);
        for (const PixelJacobian& q : px) {
          if (!q.valid) continue;
          if (residuals_out) residuals_out->push_back(std::abs(q.r));
          if (!build) continue;
          hpp += w * q.depth * q.depth;
          bp += w * q.depth * q.r;
          if (ch >= 0) {
            s_mat.block<kKfParams, kKfParams>(ch * kKfParams, ch * kKfParams).noalias() +=
                w * q.host.transpose() * q.host;
            s_rhs.segment<kKfParams>(ch * kKfParams).noalias() += w * q.r * q.host.transpose();
            h_cp[i].segment<kKfParams>(ch * kKfParams).noalias() += w * q.depth * q.host.transpose();
          }
          if (ct >= 0) {
            s_mat.block<kKfParams, kKfParams>(ct * kKfParams, ct * kKfParams).noalias() +=
                w * q.target.transpose() * q.target;
            s_rhs.segment<kKfParams>(ct * kKfParams).noalias() += w * q.r * q.target.transpose();
            h_cp[i].segment<kKfParams>(ct * kKfParams).noalias() +=
                w * q.depth * q.target.transpose();
          }
          if (ch >= 0 && ct >= 0) {
            const Eigen::Matrix<double, kKfParams, kKfParams> cross = w * q.host.transpose() * q.target;
            s_mat.block<kKfParams, kKfParams>(ch * kKfParams, ct * kKfParams) += cross;
            s_mat.block<kKfParams, kKfParams>(ct * kKfParams, ch * kKfParams) += cross.transpose();
          }
        }
      }
      if (build) {
        h_pp[i] = hpp;
        b_p[i] = bp;
      }
    }
    for (int k = 0; k < n; ++k) {
      if (column[k] < 0) continue;
      cost += inv_var_la * st[k].la * st[k].la + inv_var_b * st[k].b * st[k].b;
      if (!build) continue;
      const int c = column[k] * kKfParams;
      s_mat(c + 6, c + 6) += inv_var_la;
      s_mat(c + 7, c + 7) += inv_var_b;
      s_rhs(c + 6) += inv_var_la * st[k].la;
      s_rhs(c + 7) += inv_var_b * st[k].b;
    }
    return 0.5 * cost;
  };
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };

  std::vector<double> depth(points.size());
  for (size_t i = 0; i < points.size(); ++i) depth[i] = points[i].d;
  std::vector<double> res;
  double cost = evaluate(state, depth, true, &res);
  summary.initial_cost = cost;
  summary.initial_median_residual = median(res);
  double lambda = 1e-4;
  for (int it = 0; it < options.max_iterations; ++it) {
    ++summary.iterations;
    // The system at the current state: H_cc and b_c in s_mat / s_rhs, the points' parts.
    const Eigen::MatrixXd hcc = s_mat;
    const Eigen::VectorXd bc = s_rhs;
    bool accepted = false;
    while (!accepted && lambda < 1e8) {
      // Damped Schur complement: S = H_cc - sum H_cp H_cp^T / H_pp, rhs = b_c - sum H_cp b_p / H_pp.
      Eigen::MatrixXd schur = hcc;
      schur.diagonal() *= 1.0 + lambda;
      Eigen::VectorXd rhs = bc;
      for (size_t i = 0; i < points.size(); ++i) {
        const double hpp = h_pp[i] * (1.0 + lambda);
        schur.noalias() -= h_cp[i] * (h_cp[i].transpose() / hpp);
        rhs.noalias() -= h_cp[i] * (b_p[i] / hpp);
      }
      const Eigen::VectorXd dc = -schur.ldlt().solve(rhs);
      if (!dc.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      std::vector<KeyframeState> next = state;
      for (int k = 0; k < n; ++k) {
        if (column[k] < 0) continue;
        const Eigen::Matrix<double, kKfParams, 1> step = dc.segment<kKfParams>(column[k] * kKfParams);
        next[k].translation += step.head<3>();
        next[k].rotation = ExpSo3(step.segment<3>(3)) * state[k].rotation;
        next[k].la += step(6);
        next[k].b += step(7);
      }
      std::vector<double> next_depth = depth;
      for (size_t i = 0; i < points.size(); ++i) {
        const double dd = -(b_p[i] + h_cp[i].dot(dc)) / (h_pp[i] * (1.0 + lambda));
        next_depth[i] = std::max(1e-6, depth[i] + dd);
      }
      const double next_cost = evaluate(next, next_depth, false, nullptr);
      if (next_cost < cost) {
        const double gain = (cost - next_cost) / cost;
        state = std::move(next);
        depth = std::move(next_depth);
        cost = evaluate(state, depth, true, nullptr);
        lambda = std::max(1e-6, lambda * 0.3);
        accepted = true;
        if (gain < 1e-4) it = options.max_iterations;  // converged
      } else {
        lambda *= 8.0;
      }
    }
    if (!accepted) break;
  }
  summary.final_cost = cost;
  summary.converged = summary.final_cost <= summary.initial_cost;
  res.clear();
  evaluate(state, depth, true, &res);  // the final linearisation: posterior variances
  summary.final_median_residual = median(res);

  // Back into the keyframes: poses, brightness, and each point's inverse depth with the
  // variance of its Gauss-Newton posterior (poses held at the solution).
  for (int k = 0; k < n; ++k) {
    if (column[k] < 0) continue;
    kfs[k].world_from_kf = common::Rigid3d(Eigen::Quaterniond(state[k].rotation), state[k].translation);
    kfs[k].log_a = state[k].la;
    kfs[k].b = state[k].b;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    WindowPoint& wp = kfs[points[i].host].points[points[i].index];
    wp.refined_inv_depth = depth[i];
    wp.refined_variance = 1.0 / h_pp[i];
    wp.refined = std::isfinite(depth[i]) && depth[i] > 0.0 && std::isfinite(wp.refined_variance);
  }
  // Marginal pose covariances of the free keyframes: blocks of the inverse reduced system.
  {
    Eigen::MatrixXd schur = s_mat;
    for (size_t i = 0; i < points.size(); ++i)
      schur.noalias() -= h_cp[i] * (h_cp[i].transpose() / h_pp[i]);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(schur);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      const Eigen::MatrixXd cov = ldlt.solve(Eigen::MatrixXd::Identity(dim, dim));
      for (int k = 0; k < n; ++k) {
        if (column[k] < 0) continue;
        kfs[k].pose_covariance = cov.block<6, 6>(column[k] * kKfParams, column[k] * kKfParams);
        kfs[k].has_covariance = kfs[k].pose_covariance.allFinite();
      }
    }
  }
  summary.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace dslam::enode
