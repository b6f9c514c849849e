#include "enode/tracking/direct_tracker.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <opencv2/core.hpp>

#include "common/core/logging.h"

namespace dslam::enode {

using common::Rigid3d;

void DirectTracker::EvaluatePoints(const ReferenceLevel& ref, const common::ImageLevel& img,
                                   const State& s, size_t begin, size_t end,
                                   PointTerms* out) const {
  const Eigen::Matrix3f R = s.pose.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = s.pose.translation.cast<float>();
  const float fx = ref.fx, fy = ref.fy, cx = ref.cx, cy = ref.cy;
  const float a = s.a, b = s.b;
  const float var_i2 = 2.f * options_.sigma_intensity * options_.sigma_intensity;
  const float k = options_.huber_k;
  const float max_x = img.width - 2.f, max_y = img.height - 2.f;
  const common::Texel* tex = img.texels.data();
  const int w = img.width;
  const bool affine = options_.estimate_affine;
  const bool vignetted = !vignette_.identity();
  for (size_t i = begin; i < end; ++i) {
    out->state[i] = PointTerms::kSkipped;
    const float rx = ref.ray_x[i], ry = ref.ray_y[i], d = ref.inv_depth[i];
    const float depth = ref.depth[i];
    // Y' = R * ray + t * d  (the point times its inverse depth, in the frame).
    const float px = R(0, 0) * rx + R(0, 1) * ry + R(0, 2) + t.x() * d;
    const float py = R(1, 0) * rx + R(1, 1) * ry + R(1, 2) + t.y() * d;
    const float pz = R(2, 0) * rx + R(2, 1) * ry + R(2, 2) + t.z() * d;
    if (pz <= 1e-6f) continue;
    const float ipz = 1.f / pz;
    const float u = fx * px * ipz + cx, v = fy * py * ipz + cy;
    if (!(u >= 1.f && v >= 1.f && u < max_x && v < max_y)) continue;
    common::Texel T = common::InterpolateBilinear(tex, w, u, v);
    float ref_intensity = ref.intensity[i];
    if (vignetted) {
      // Both sides divided by the fall-off at their pixel; the fall-off's own gradient is
      // left out of the Jacobian (it is smooth against the edges that are tracked).
      const float wf = vignette_.InverseAt(vignette_.Rho2(u, v, cx, cy, ref.level));
      T.intensity *= wf;
      T.gx *= wf;
      T.gy *= wf;
      ref_intensity = divided_ref_intensity_[ref.level][i];
    }
    const float r = a * T.intensity + b - ref_intensity;
    // Point in the frame: Y = Y' / d; 1 / Y.z = d / pz.
    const float iz = d * ipz;
    const float X = px * ipz, Yy = py * ipz;  // Y.x / Y.z, Y.y / Y.z
    const float gu = a * T.gx * fx, gvv = a * T.gy * fy;
    const float j0 = gu * iz, j1 = gvv * iz, j2 = -(gu * X + gvv * Yy) * iz;
    // Y = (X, Yy, 1) / iz; J_w = Y x J_v.
    const float yz = pz * depth, yx = X * yz, yy = Yy * yz;
    const float j3 = yy * j2 - yz * j1, j4 = yz * j0 - yx * j2, j5 = yx * j1 - yy * j0;
    // dr/dd = J_v . dY/dd with dY/dd = -(Y - t) / d.
    const float drdd = -(j0 * (yx - t.x()) + j1 * (yy - t.y()) + j2 * (yz - t.z())) * depth;
    const float var = var_i2 + drdd * drdd * ref.variance[i];
    const float e2 = r * r / var;
    float wh = 1.f;
    if (e2 > k * k) {
      const float ae = std::sqrt(e2);
      wh = k / ae;
      out->cost[i] = 2.f * k * ae - k * k;
      out->state[i] = PointTerms::kOutlier;
    } else {
      out->cost[i] = e2;
      out->state[i] = PointTerms::kInlier;
    }
    float* J = &out->jacobian[8 * i];
    J[0] = j0;
    J[1] = j1;
    J[2] = j2;
    J[3] = j3;
    J[4] = j4;
    J[5] = j5;
    J[6] = affine ? T.intensity : 0.f;
    J[7] = affine ? 1.f : 0.f;
    out->residual[i] = r;
    out->weight[i] = wh / var;
  }
}

void DirectTracker::Evaluate(const ReferenceLevel& ref, const common::ImageLevel& img,
                             const State& s, const State& prior, Accumulator* acc) const {
  acc->H.setZero();
  acc->g.setZero();
  acc->cost = 0.0;
  acc->valid = acc->good = 0;
  acc->total = static_cast<int>(ref.size());
  point_evaluations_ += acc->total;
  const size_t n = ref.size();
  terms_.Resize(n);
  // The points' terms in parallel chunks (each writes only its points), then one pass in
  // point order sums them: the same sums, to the bit, whatever the split or thread count.
  const int chunks = static_cast<int>(std::min<size_t>(kEvaluateChunks, n / kPointsPerChunk));
  if (chunks <= 1) {
    EvaluatePoints(ref, img, s, 0, n, &terms_);
  } else {
    cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
      for (int c = range.start; c < range.end; ++c)
        EvaluatePoints(ref, img, s, n * c / chunks, n * (c + 1) / chunks, &terms_);
    }, chunks);
  }
  // Fixed-size normal equations (vectorised rank-1 updates).
  Eigen::Matrix<float, 8, 8> H = Eigen::Matrix<float, 8, 8>::Zero();
  Eigen::Matrix<float, 8, 1> G = Eigen::Matrix<float, 8, 1>::Zero();
  float cost = 0.f;
  int valid = 0, good = 0;
  for (size_t i = 0; i < n; ++i) {
    if (terms_.state[i] == PointTerms::kSkipped) continue;
    cost += terms_.cost[i];
    good += terms_.state[i] == PointTerms::kInlier ? 1 : 0;
    ++valid;
    const Eigen::Map<const Eigen::Matrix<float, 8, 1>> J(&terms_.jacobian[8 * i]);
    const Eigen::Matrix<float, 8, 1> wJ = terms_.weight[i] * J;
    H.noalias() += wJ * J.transpose();
    G.noalias() += wJ * terms_.residual[i];
  }
  acc->H = H;
  acc->g = G;
  if (options_.estimate_affine) {
    const float wa = options_.affine_prior_a * std::max(valid, 1);
    const float wb = options_.affine_prior_b * std::max(valid, 1);
    acc->H(6, 6) += wa;
    acc->H(7, 7) += wb;
    acc->g(6) += wa * (s.a - prior.a);
    acc->g(7) += wb * (s.b - prior.b);
    cost += wa * (s.a - prior.a) * (s.a - prior.a) + wb * (s.b - prior.b) * (s.b - prior.b);
  } else {
    acc->H(6, 6) = acc->H(7, 7) = 1.f;
  }
  acc->cost = cost;
  acc->valid = valid;
  acc->good = good;
}

DirectTracker::Accumulator DirectTracker::OptimiseLevel(const ReferenceLevel& ref,
                                                        const common::ImageLevel& img,
                                                        State* state, const State& prior,
                                                        int max_iterations) {
  Accumulator cur;
  Evaluate(ref, img, *state, prior, &cur);
  if (cur.valid < options_.min_points) return cur;
  float lambda = 0.01f;
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::Matrix<float, 8, 8> A = cur.H;
    for (int p = 0; p < 8; ++p) A(p, p) *= (1.f + lambda);
    Eigen::Matrix<float, 8, 1> g = cur.g;
    if (held_rotation_) {  // no rotation step: rows and columns 3-5 decoupled, zero gradient
      A.middleRows<3>(3).setZero();
      A.middleCols<3>(3).setZero();
      A.block<3, 3>(3, 3).setIdentity();
      g.segment<3>(3).setZero();
    }
    const Eigen::Matrix<float, 8, 1> delta = -A.ldlt().solve(g);
    if (!delta.allFinite()) break;
    State next = *state;
    next.pose = Rigid3d::Exp(delta.head<6>().cast<double>()) * state->pose;
    if (options_.estimate_affine) {
      next.a += delta(6);
      next.b += delta(7);
    }
    Accumulator trial;
    Evaluate(ref, img, next, prior, &trial);
    if (trial.valid >= options_.min_points && trial.MeanCost() < cur.MeanCost()) {
      const double gain = (cur.MeanCost() - trial.MeanCost()) / cur.MeanCost();
      *state = next;
      cur = trial;
      lambda = std::max(lambda * 0.5f, 1e-4f);
      if (gain < options_.min_relative_gain || delta.head<6>().norm() < 1e-6f) break;
    } else {
      lambda *= 5.f;
      if (lambda > 1e3f) break;
    }
  }
  return cur;
}

TrackResult DirectTracker::TrackFrom(const TrackingReference& ref,
                                     const common::ImagePyramid& frame, State start,
                                     const State& prior, int finest_level, int coarsest_level) {
  const int num_levels = std::min<int>(frame.num_levels(), static_cast<int>(ref.levels.size()));
  const int coarsest =
      std::min(coarsest_level >= 0 ? coarsest_level : options_.coarsest_level, num_levels - 1);
  const int finest = std::min(finest_level, coarsest);
  State s = start;
  if (held_rotation_) s.pose.rotation = *held_rotation_;
  Accumulator acc;
  for (int l = coarsest; l >= finest; --l) {
    const int iterations = l == 0 ? options_.max_iterations_level0 : options_.max_iterations;
    acc = OptimiseLevel(ref.levels[l], frame.level(l), &s, prior, iterations);
  }
  TrackResult res;
  res.frame_from_kf = s.pose;
  res.affine_a = s.a;
  res.affine_b = s.b;
  res.points = acc.total;
  res.good_fraction = acc.total > 0 ? static_cast<float>(acc.good) / acc.total : 0.f;
  res.inside_fraction = acc.total > 0 ? static_cast<float>(acc.valid) / acc.total : 0.f;
  res.inlier_fraction = acc.valid > 0 ? static_cast<float>(acc.good) / acc.valid : 0.f;
  res.mean_cost = static_cast<float>(acc.MeanCost());
  const float k = options_.huber_k;
  res.score = static_cast<float>(acc.Score(3.f * k * k));  // Huber cost of a 2k residual
  res.lost = acc.valid < options_.min_points || acc.good < options_.min_good_points ||
             res.inlier_fraction < options_.lost_inlier_fraction ||
             !s.pose.translation.allFinite();
  res.information = acc.H.topLeftCorner<6, 6>().cast<double>();
  return res;
}

namespace {

// Which of two alignments of the same frame wins: one that is not lost beats a lost one,
// then the photometric score decides.
bool Better(const TrackResult& a, const TrackResult& b) {
  return (b.lost && !a.lost) || (a.lost == b.lost && a.score < b.score);
}

// The 26 directions of a 3x3x3 neighbourhood: axes, their pairs and triples, unit length.
std::vector<Eigen::Vector3d> RingDirections() {
  std::vector<Eigen::Vector3d> dirs;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) dirs.push_back(Eigen::Vector3d(x, y, z).normalized());
  return dirs;
}

}  // namespace

TrackResult DirectTracker::Track(const TrackingReference& ref, const common::ImagePyramid& frame,
                                 const Rigid3d& guess, float a, float b,
                                 const std::vector<Rigid3d>& alternatives, float expected_inliers,
                                 const Rigid3d* second_guess) {
  point_evaluations_ = 0;
  // The keyframe side of every comparison divided by the fall-off once per call, not per
  // evaluation (Evaluate reads it by level and point).
  if (!vignette_.identity()) {
    divided_ref_intensity_.resize(ref.levels.size());
    for (size_t l = 0; l < ref.levels.size(); ++l) {
      const ReferenceLevel& level = ref.levels[l];
      std::vector<float>& out = divided_ref_intensity_[l];
      out.resize(level.size());
      for (size_t i = 0; i < level.size(); ++i)
        out[i] = level.intensity[i] *
                 vignette_.InverseAt(vignette_.Rho2(level.fx * level.ray_x[i] + level.cx,
                                                    level.fy * level.ray_y[i] + level.cy, level.cx,
                                                    level.cy, level.level));
    }
  }
  const State prior{guess, a, b};
  TrackResult first = TrackFrom(ref, frame, prior, prior, options_.finest_level);
  first.point_evaluations = point_evaluations_;
  const float want =
      std::max(options_.lost_inlier_fraction, options_.retry_ratio * expected_inliers);
  if (!first.lost && first.inlier_fraction >= want) return first;
  if (second_guess) {
    TrackResult second = TrackFrom(ref, frame, State{*second_guess, a, b}, prior, options_.finest_level);
    second.attempts = 2;
    second.point_evaluations = point_evaluations_;
    if (!second.lost && second.inlier_fraction >= want) return second;
    if (Better(second, first)) first = second;
  }
  // More hypotheses: the caller's alternatives, then rotations around the guess (a camera
  // turning faster or slower than it did). Each is aligned on the coarse levels only.
  std::vector<Rigid3d> starts = alternatives;
  static const std::vector<Eigen::Vector3d> kDirections = RingDirections();
  for (double angle : options_.ring_rotations_rad)
    for (const Eigen::Vector3d& dir : kDirections) {
      Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
      xi.tail<3>() = angle * dir;
      // Rotation about the camera centre of the frame: frame_from_kf' = R * frame_from_kf.
      starts.push_back(Rigid3d::Exp(xi) * guess);
    }
  const int coarse_finest = std::min(options_.coarsest_level, options_.hypothesis_finest_level);
  struct Coarse {
    float score;
    State state;
    Rigid3d start;
  };
  std::vector<Coarse> coarse;
  coarse.reserve(starts.size());
  for (const Rigid3d& start : starts) {
    const TrackResult r = TrackFrom(ref, frame, State{start, a, b}, prior, coarse_finest);
    if (r.inside_fraction > 0.f)
      coarse.push_back({r.score, State{r.frame_from_kf, r.affine_a, r.affine_b}, start});
  }
  std::sort(coarse.begin(), coarse.end(),
            [](const auto& x, const auto& y) { return x.score < y.score; });
  TrackResult best = first;
  const int refine = std::min<int>(options_.refine_best, static_cast<int>(coarse.size()));
  for (int i = 0; i < refine; ++i) {
    const TrackResult r = TrackFrom(ref, frame, coarse[i].state, prior, options_.finest_level,
                                    std::max(coarse_finest - 1, options_.finest_level));
    // A hypothesis whose alignment slid far from where it started found another basin
    // (a pan half out of the keyframe's view can score a pose that keeps more points inside
    // better than the true one): not taken.
    const double slide_deg =
        common::RotationAngle((r.frame_from_kf * coarse[i].start.Inverse()).rotation) * 180 / M_PI;
    if (slide_deg > options_.max_hypothesis_slide_deg) continue;
    if (Better(r, best)) best = r;
  }
  const Rigid3d best_from_first = best.frame_from_kf * first.frame_from_kf.Inverse();
  DSLAM_VLOG(2, "tracking") << "hypotheses: first inliers " << first.inlier_fraction << " score "
                            << first.score << (first.lost ? " (lost)" : "") << ", want " << want
                            << "; best of " << starts.size() << ": inliers " << best.inlier_fraction
                            << " score " << best.score << ", "
                            << common::RotationAngle(best_from_first.rotation) * 180 / M_PI
                            << " deg from the first";
  best.attempts = (second_guess ? 2 : 1) + static_cast<int>(starts.size());
  best.searched = true;
  best.point_evaluations = point_evaluations_;
  return best;
}

VignetteSample DirectTracker::SampleVignette(const TrackingReference& ref,
                                             const common::ImagePyramid& frame,
                                             const TrackResult& result,
                                             const common::Vignette& model,
                                             const VignetteEstimatorOptions& options) const {
  VignetteSample out;
  if (ref.levels.empty() || frame.num_levels() == 0 || result.lost) return out;
  const ReferenceLevel& l = ref.levels[0];
  const common::ImageLevel& img = frame.level(0);
  const Eigen::Matrix3f R = result.frame_from_kf.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = result.frame_from_kf.translation.cast<float>();
  const float max_x = img.width - 2.f, max_y = img.height - 2.f;
  const float max_r = options.max_residual_sigmas * std::sqrt(2.f) * options_.sigma_intensity;
  const size_t stride = static_cast<size_t>(std::max(1, options.point_stride));
  common::PinholeCamera camera;
  camera.width = l.width;
  camera.height = l.height;
  camera.cx = l.cx;
  camera.cy = l.cy;
  auto rho2 = [&](float u, float v) { return common::Vignette::NormalisedRho2(camera, u, v); };
  for (size_t i = 0; i < l.size(); i += stride) {
    const float rx = l.ray_x[i], ry = l.ray_y[i], d = l.inv_depth[i];
    const Eigen::Vector3f p = R * Eigen::Vector3f(rx, ry, 1.f) + t * d;
    if (p.z() <= 1e-6f) continue;
    const float u = l.fx * p.x() / p.z() + l.cx, v = l.fy * p.y() / p.z() + l.cy;
    if (!(u >= 1.f && v >= 1.f && u < max_x && v < max_y)) continue;
    const float raw_f = common::InterpolateBilinear(img.intensity.data(), img.width, u, v);
    const float raw_k = l.intensity[i];
    if (raw_f < options.min_intensity || raw_f > options.max_intensity ||
        raw_k < options.min_intensity || raw_k > options.max_intensity)
      continue;
    const float uk = l.fx * rx + l.cx, vk = l.fy * ry + l.cy;
    // An inlier of the comparison under the latest fit (a loose test: the frame's exposure
    // is taken out of the fit by the frame's mean anyway).
    const float wf = model.InverseAtPixel(u, v), wk = model.InverseAtPixel(uk, vk);
    if (std::abs(result.affine_a * raw_f * wf + result.affine_b - raw_k * wk) > max_r) continue;
    const double rho_f = rho2(u, v), rho_k = rho2(uk, vk);
    out.log_ratio.push_back(std::log(static_cast<double>(raw_f)) - std::log(static_cast<double>(raw_k)));
    out.basis_difference.emplace_back(rho_f - rho_k, rho_f * rho_f - rho_k * rho_k);
  }
  return out;
}

}  // namespace dslam::enode
