// SE(3) direct image alignment of a frame against the current keyframe (semi-dense
// points), coarse to fine, Levenberg-Marquardt on 6 pose + 2 affine brightness parameters,
// variance-normalised residuals with Huber weights (docs/enode.md, "Tracking").
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"
#include "enode/tracking/tracking_reference.h"
#include "enode/tracking/vignette_estimator.h"

namespace dslam::enode {

struct TrackerOptions {
  int coarsest_level = 4;   // clipped to the pyramid
  int finest_level = 0;
  int max_iterations = 10;  // per level
  int max_iterations_level0 = 5;  // full resolution: the start is already close
  // Stop a level when an accepted step lowers the mean cost by less than this fraction.
  float min_relative_gain = 1e-3f;
  float sigma_intensity = 4.f;  // image noise, grey levels
  float huber_k = 1.5f;         // Huber threshold on the normalised residual
  bool estimate_affine = true;
  // Prior weights (per point, relative to a unit-variance residual) keeping the affine
  // brightness a*I + b close to its start: a change of 1 in a costs like this many
  // points with a 1-sigma residual.
  float affine_prior_a = 1.f;
  float affine_prior_b = 1e-4f;
  // More starting hypotheses are tried when the first result is lost or its inlier
  // fraction (points within the Huber threshold among those inside the frame) falls below
  // this ratio of the expected one (the previous frame's).
  float retry_ratio = 0.85f;
  // Rotation hypotheses around the guess (radians): 26 directions (axes, their pairs and
  // triples) at each of these angles. Fast turns put the constant-velocity guess degrees
  // away; the coarse levels converge from a few pixels, so the ring spans that gap.
  std::vector<double> ring_rotations_rad = {0.02, 0.05, 0.1};
  // Hypotheses are aligned on the coarse levels down to this one, ranked by their cost
  // there; the best `refine_best` are aligned to the finest level and the one with the
  // lowest photometric cost wins.
  int hypothesis_finest_level = 4;
  int refine_best = 3;
  // A hypothesis whose aligned rotation ends further than this from its start is not taken.
  // Winning hypotheses slide up to 8 deg on KITTI 07 and the renders; in a 15 deg-a-frame pan
  // (S01-A-PAN at --stride 3) two slid 51-57 deg to poses 45 deg off that scored better.
  double max_hypothesis_slide_deg = 20.0;
  // Lost: fewer than min_points inside, an inlier fraction below lost_inlier_fraction, or
  // fewer than min_good_points inliers.
  float lost_inlier_fraction = 0.25f;
  int min_good_points = 100;
  int min_points = 50;
};

struct TrackResult {
  common::Rigid3d frame_from_kf;
  float affine_a = 1.f, affine_b = 0.f;
  float good_fraction = 0.f;    // finest level: points inside and within the Huber threshold
  float inside_fraction = 0.f;  // finest level: points projecting inside the frame
  float inlier_fraction = 0.f;  // finest level: good / inside (independent of the overlap)
  float mean_cost = 0.f;        // finest level, per valid point
  // Finest level, per point, points outside the frame counted at a fixed penalty: what
  // hypotheses are compared by (a pose that pushes points out of view gains nothing).
  float score = 1e30f;
  int points = 0;
  bool lost = true;
  int attempts = 1;            // hypotheses tried
  bool searched = false;       // the first guesses fell short: the hypotheses were searched
  int point_evaluations = 0;  // points evaluated over all levels and iterations
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

class DirectTracker {
 public:
  explicit DirectTracker(TrackerOptions options) : options_(options) {}

  // Aligns `frame` to `ref` from the start `guess` (frame_from_kf) and brightness (a, b).
  // When the result is poor (lost, or inlier fraction below retry_ratio *
  // expected_inliers), aligns from `second_guess` the same way if there is one, and when
  // that is poor too tries more hypotheses: `alternatives` (e.g. zero, half and double
  // motion) and a ring of rotations around the guess, each on the coarse levels; the best
  // are refined to the finest level and the result with the lowest photometric score wins.
  TrackResult Track(const TrackingReference& ref, const common::ImagePyramid& frame,
                    const common::Rigid3d& guess, float a, float b,
                    const std::vector<common::Rigid3d>& alternatives = {},
                    float expected_inliers = 0.f,
                    const common::Rigid3d* second_guess = nullptr);

  const TrackerOptions& options() const { return options_; }

  // A diagnostic (enode --oracle-tracking): the next Track calls keep frame_from_kf's
  // rotation at `rotation` and estimate only the translation and the brightness; null: the
  // whole pose again. The information returned is still the photometric one.
  void HoldRotation(const std::optional<Eigen::Quaterniond>& rotation) { held_rotation_ = rotation; }

  // The camera's fall-off the comparisons divide by (identity: none).
  void SetVignette(const common::Vignette& vignette) { vignette_ = vignette; }
  const common::Vignette& vignette() const { return vignette_; }
  // What `result` (from Track on these) says of the fall-off: the estimator's evidence,
  // from raw intensities, at the points that are inliers under `model` (the latest fit).
  VignetteSample SampleVignette(const TrackingReference& ref, const common::ImagePyramid& frame,
                                const TrackResult& result, const common::Vignette& model,
                                const VignetteEstimatorOptions& options) const;

 private:
  struct Accumulator {
    Eigen::Matrix<float, 8, 8> H = Eigen::Matrix<float, 8, 8>::Zero();
    Eigen::Matrix<float, 8, 1> g = Eigen::Matrix<float, 8, 1>::Zero();
    double cost = 0.0;
    int valid = 0;
    int good = 0;
    int total = 0;
    double MeanCost() const { return valid > 0 ? cost / valid : 1e30; }
    // Per point, those outside the frame at `outside_cost` each.
    double Score(double outside_cost) const {
      return total > 0 ? (cost + (total - valid) * outside_cost) / total : 1e30;
    }
  };
  struct State {
    common::Rigid3d pose;
    float a = 1.f, b = 0.f;
  };

  // Coarse to fine from `start` (affine prior `prior`), from `coarsest_level` (-1 = the
  // options') to `finest_level`.
  TrackResult TrackFrom(const TrackingReference& ref, const common::ImagePyramid& frame,
                        State start, const State& prior, int finest_level,
                        int coarsest_level = -1);
  // Runs LM at one level; returns the final evaluation there.
  Accumulator OptimiseLevel(const ReferenceLevel& ref, const common::ImageLevel& img,
                            State* state, const State& prior, int max_iterations);
  void Evaluate(const ReferenceLevel& ref, const common::ImageLevel& img, const State& s,
                const State& prior, Accumulator* acc) const;
  // Per point of an evaluation: whether it counts (outside the frame or behind the camera:
  // skipped), its Huber cost, Jacobian, residual and weight. Filled in parallel chunks,
  // summed in point order.
  struct PointTerms {
    enum : unsigned char { kSkipped, kInlier, kOutlier };
    std::vector<unsigned char> state;
    std::vector<float> cost, residual, weight;
    std::vector<float> jacobian;  // 8 per point
    void Resize(size_t n) {
      state.resize(n);
      cost.resize(n);
      residual.resize(n);
      weight.resize(n);
      jacobian.resize(8 * n);
    }
  };
  void EvaluatePoints(const ReferenceLevel& ref, const common::ImageLevel& img, const State& s,
                      size_t begin, size_t end, PointTerms* out) const;
  // A level is split into min(kEvaluateChunks, points / kPointsPerChunk) chunks for the
  // machine's threads; below 2 chunks it runs on the calling thread (a hand-off would cost
  // more than it saves).
  static constexpr size_t kEvaluateChunks = 4;
  static constexpr size_t kPointsPerChunk = 1500;

  TrackerOptions options_;
  common::Vignette vignette_;
  std::optional<Eigen::Quaterniond> held_rotation_;
  // With a vignette: per level and point, the reference intensity divided by the fall-off
  // (filled by Track for its reference).
  std::vector<std::vector<float>> divided_ref_intensity_;
  mutable int point_evaluations_ = 0;  // per Track() call
  mutable PointTerms terms_;            // Evaluate's scratch, reused
};

}  // namespace dslam::enode
