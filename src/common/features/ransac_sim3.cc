#include "common/features/ransac_sim3.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "common/geometry/umeyama.h"

namespace dslam::common {
namespace {

// Area of the triangle over its longest side squared: 0 for collinear points, ~0.43 at best.
double TriangleShape(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                     const Eigen::Vector3d& p2) {
  const double area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  const double longest =
      std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()});
  return longest > 0.0 ? area / longest : 0.0;
}

Result<Sim3d> Align(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                    const std::vector<int>& idx, bool estimate_scale) {
  std::vector<Eigen::Vector3d> src, dst;
  src.reserve(idx.size());
  dst.reserve(idx.size());
  for (int i : idx) {
    src.push_back(a[i]);
    dst.push_back(b[i]);
  }
  return AlignUmeyama(src, dst, estimate_scale);
}

double RmsRelativeError(const Sim3d& t, const std::vector<Eigen::Vector3d>& a,
                        const std::vector<Eigen::Vector3d>& b, const std::vector<int>& idx) {
  if (idx.empty()) return 0.0;
  double sum = 0.0;
  for (int i : idx) sum += (b[i] - t * a[i]).squaredNorm() / std::max(b[i].squaredNorm(), 1e-18);
  return std::sqrt(sum / idx.size());
}

}  // namespace

Status RansacSim3Options::Check() const {
  if (max_iterations < 1 || min_iterations < 0 || min_iterations > max_iterations)
    return Status::Error("ransac: need 0 <= min_iterations <= max_iterations, max >= 1");
  if (!(confidence > 0.0 && confidence < 1.0))
    return Status::Error("ransac: confidence must be in (0, 1)");
  if (!(relative_threshold > 0.0)) return Status::Error("ransac: threshold must be positive");
  if (min_inliers < 3) return Status::Error("ransac: min_inliers must be >= 3");
  if (refine_rounds < 0) return Status::Error("ransac: refine_rounds must be >= 0");
  return Status::Ok();
}

std::vector<int> Sim3Inliers(const Sim3d& b_from_a, const std::vector<Eigen::Vector3d>& points_a,
                             const std::vector<Eigen::Vector3d>& points_b,
                             double relative_threshold) {
  const Sim3d a_from_b = b_from_a.Inverse();
  const double t2 = relative_threshold * relative_threshold;
  std::vector<int> inliers;
  for (size_t i = 0; i < points_a.size(); ++i) {
    const Eigen::Vector3d& a = points_a[i];
    const Eigen::Vector3d& b = points_b[i];
    if ((b - b_from_a * a).squaredNorm() > t2 * b.squaredNorm()) continue;
    if ((a - a_from_b * b).squaredNorm() > t2 * a.squaredNorm()) continue;
    inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

Result<RansacSim3Result> EstimateSim3Ransac(const std::vector<Eigen::Vector3d>& points_a,
                                            const std::vector<Eigen::Vector3d>& points_b,
                                            const RansacSim3Options& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  if (points_a.size() != points_b.size())
    return Status::Error("ransac: point sets differ in size");
  const int n = static_cast<int>(points_a.size());
  if (n < 3 || n < options.min_inliers)
    return Status::Error("ransac: " + std::to_string(n) + " pairs are too few");

  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> best_inliers;
  Sim3d best_model;
  int needed = options.max_iterations;
  int it = 0;
  for (; it < std::max(needed, options.min_iterations) && it < options.max_iterations; ++it) {
    int s0 = pick(rng), s1 = pick(rng), s2 = pick(rng);
    if (s0 == s1 || s1 == s2 || s0 == s2) continue;
    if (TriangleShape(points_a[s0], points_a[s1], points_a[s2]) < options.min_sample_shape ||
        TriangleShape(points_b[s0], points_b[s1], points_b[s2]) < options.min_sample_shape)
      continue;
    const Result<Sim3d> model = Align(points_a, points_b, {s0, s1, s2}, options.estimate_scale);
    if (!model.ok() || !model->IsFinite()) continue;
    std::vector<int> inliers = Sim3Inliers(*model, points_a, points_b, options.relative_threshold);
    if (inliers.size() <= best_inliers.size()) continue;
    best_inliers = std::move(inliers);
    best_model = *model;
    const double w = static_cast<double>(best_inliers.size()) / n;
    const double p_fail = 1.0 - w * w * w;
    if (p_fail <= 1e-12) {
      needed = 0;
    } else {
      const double k = std::log(1.0 - options.confidence) / std::log(p_fail);
      needed = static_cast<int>(std::min<double>(std::ceil(k), options.max_iterations));
    }
  }
  if (static_cast<int>(best_inliers.size()) < options.min_inliers)
    return Status::Error("ransac: best model has " + std::to_string(best_inliers.size()) +
                         " inliers, fewer than " + std::to_string(options.min_inliers));

  // Refine: least squares on the inlier set, re-select the inliers with that model, until
  // the set stops changing. The minimal-sample model is kept only if refinement breaks down.
  for (int round = 0; round < options.refine_rounds; ++round) {
    const Result<Sim3d> refined =
        Align(points_a, points_b, best_inliers, options.estimate_scale);
    if (!refined.ok() || !refined->IsFinite()) break;
    std::vector<int> inliers =
        Sim3Inliers(*refined, points_a, points_b, options.relative_threshold);
    if (static_cast<int>(inliers.size()) < options.min_inliers) break;
    best_model = *refined;
    if (inliers == best_inliers) break;
    best_inliers = std::move(inliers);
  }
  if (static_cast<int>(best_inliers.size()) < options.min_inliers)
    return Status::Error("ransac: too few inliers after refinement");

  RansacSim3Result out;
  out.b_from_a = best_model;
  out.inliers = std::move(best_inliers);
  out.rms_relative_error = RmsRelativeError(best_model, points_a, points_b, out.inliers);
  out.iterations = it;
  return out;
}

}  // namespace dslam::common
