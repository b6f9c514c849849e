// SE(3) direct image alignment of a frame against the current keyframe (semi-dense
// points), coarse to fine, Levenberg-Marquardt on 6 pose + 2 affine brightness parameters,
// variance-normalised residuals with Huber weights (docs/enode.md, "Tracking").
#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"
#include "enode/tracking/tracking_reference.h"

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
  // Perturbed starts are tried when the good fraction falls below this ratio of the
  // expected one (the previous frame's).
  float retry_ratio = 0.8f;
  // Below this finest-level good fraction the frame is lost.
  float lost_good_fraction = 0.25f;
  int min_points = 50;
};

struct TrackResult {
  common::Rigid3d frame_from_kf;
  float affine_a = 1.f, affine_b = 0.f;
  float good_fraction = 0.f;    // finest level: points inside and within the Huber threshold
  float inside_fraction = 0.f;  // finest level: points projecting inside the frame
  float mean_cost = 0.f;        // finest level, per valid point
  int points = 0;
  bool lost = true;
  int attempts = 1;
  int point_evaluations = 0;  // points evaluated over all levels and iterations
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

class DirectTracker {
 public:
  explicit DirectTracker(TrackerOptions options) : options_(options) {}

  // Aligns `frame` to `ref` from the start `guess` (frame_from_kf) and brightness (a, b).
  // When the result is poor (lost, or good fraction below retry_ratio * expected_good),
  // retries from perturbed starts (`alternatives` are more guesses,
  // e.g. zero motion) and keeps the best.
  TrackResult Track(const TrackingReference& ref, const common::ImagePyramid& frame,
                    const common::Rigid3d& guess, float a, float b,
                    const std::vector<common::Rigid3d>& alternatives = {},
                    float expected_good = 0.f);

  const TrackerOptions& options() const { return options_; }

 private:
  struct Accumulator {
    Eigen::Matrix<float, 8, 8> H = Eigen::Matrix<float, 8, 8>::Zero();
    Eigen::Matrix<float, 8, 1> g = Eigen::Matrix<float, 8, 1>::Zero();
    double cost = 0.0;
    int valid = 0;
    int good = 0;
    int total = 0;
    double MeanCost() const { return valid > 0 ? cost / valid : 1e30; }
  };
  struct State {
    common::Rigid3d pose;
    float a = 1.f, b = 0.f;
  };

  TrackResult TrackFrom(const TrackingReference& ref, const common::ImagePyramid& frame,
                        State start, int finest_level);
  // Runs LM at one level; returns the final evaluation there.
  Accumulator OptimiseLevel(const ReferenceLevel& ref, const common::ImageLevel& img,
                            State* state, const State& prior, int max_iterations);
  void Evaluate(const ReferenceLevel& ref, const common::ImageLevel& img, const State& s,
                const State& prior, Accumulator* acc) const;

  TrackerOptions options_;
  mutable int point_evaluations_ = 0;  // per Track() call
};

}  // namespace dslam::enode
