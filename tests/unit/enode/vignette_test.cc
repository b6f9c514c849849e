// The camera vignette (common/camera/vignette.h) and its estimator from tracked points'
// log-intensity ratios (enode/tracking/vignette_estimator.h).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/camera/vignette.h"
#include "enode/tracking/vignette_estimator.h"
#include "support/plane_keyframe.h"

namespace dslam::enode {
namespace {

common::PinholeCamera Camera() { return testing::SmallCamera(); }

TEST(Vignette, InverseFollowsTheModelAndTheFarthestCornerIsAtRadiusOne) {
  const common::PinholeCamera cam = Camera();
  const common::Vignette v(cam, -0.3, -0.1);
  EXPECT_FALSE(v.identity());
  EXPECT_NEAR(common::Vignette::NormalisedRho2(cam, 0, 0), 1.0, 1e-12);
  EXPECT_NEAR(common::Vignette::NormalisedRho2(cam, cam.cx, cam.cy), 0.0, 1e-12);
  for (double rho2 : {0.0, 0.1, 0.37, 0.8, 1.0, 1.3}) {
    const double truth = std::exp(0.3 * rho2 + 0.1 * rho2 * rho2);  // 1 / V
    EXPECT_NEAR(v.InverseAt(static_cast<float>(rho2)), truth, 2e-5 * truth) << rho2;
  }
  EXPECT_NEAR(v.InverseAtPixel(0.f, 0.f), std::exp(0.4), 1e-4);
  // Level-2 pixel offsets are a quarter of level 0's.
  const float cx2 = static_cast<float>((cam.cx + 0.5) / 4 - 0.5), cy2 = static_cast<float>((cam.cy + 0.5) / 4 - 0.5);
  EXPECT_NEAR(v.Rho2(cx2 + 10.f, cy2, cx2, cy2, 2), v.Rho2(static_cast<float>(cam.cx) + 40.f, static_cast<float>(cam.cy),
                                                          static_cast<float>(cam.cx), static_cast<float>(cam.cy), 0),
              1e-6);
  const common::Vignette none;
  EXPECT_TRUE(none.identity());
  EXPECT_EQ(none.InverseAt(0.7f), 1.f);
  EXPECT_EQ(none.InverseAtPixel(3.f, 4.f), 1.f);
}

// Points seen at two radii in frames of changing exposure, their intensities following
// V = exp(v1 rho^2 + v2 rho^4) plus noise.
VignetteSample Frame(std::mt19937* rng, double v1, double v2, double exposure, double spread) {
  std::uniform_real_distribution<double> r(0.0, 1.0), step(-spread, spread);
  std::normal_distribution<double> noise(0.0, 0.02);
  VignetteSample s;
  for (int i = 0; i < 400; ++i) {
    const double rk = r(*rng), rf = std::clamp(rk + step(*rng), 0.0, 1.2);
    auto log_v = [&](double rho2) { return v1 * rho2 + v2 * rho2 * rho2; };
    s.log_ratio.push_back(log_v(rf) - log_v(rk) + exposure + noise(*rng));
    s.basis_difference.emplace_back(rf - rk, rf * rf - rk * rk);
  }
  return s;
}

TEST(VignetteEstimator, RecoversTheFallOffWhateverTheExposure) {
  VignetteEstimator est(Camera(), VignetteEstimatorOptions());
  std::mt19937 rng(3);
  for (int f = 0; f < 60; ++f) est.Add(Frame(&rng, -0.32, -0.1, 0.05 * std::sin(f * 0.3), 0.3));
  EXPECT_EQ(est.frames(), 60);
  // The two terms trade off against each other; the fall-off they make is what counts:
  // within 3 % of the brightness from the centre to the farthest corner.
  EXPECT_FALSE(est.current().identity());
  for (float rho2 : {0.25f, 0.5f, 0.75f, 1.f}) {
    const double truth = std::exp(0.32 * rho2 + 0.1 * rho2 * rho2);
    EXPECT_NEAR(est.current().InverseAt(rho2) / truth, 1.0, 0.03) << rho2;
  }
}

TEST(VignetteEstimator, NoFallOffOrNoMotionKeepsTheIdentity) {
  std::mt19937 rng(5);
  VignetteEstimator flat(Camera(), VignetteEstimatorOptions());
  for (int f = 0; f < 60; ++f) flat.Add(Frame(&rng, 0.0, 0.0, 0.1, 0.3));
  EXPECT_LT(std::abs(flat.estimate()(0) + flat.estimate()(1)), 0.03);
  EXPECT_TRUE(flat.current().identity());
  // Points that never move across the image say nothing of the fall-off: the prior holds.
  VignetteEstimator still(Camera(), VignetteEstimatorOptions());
  for (int f = 0; f < 60; ++f) still.Add(Frame(&rng, -0.5, 0.0, 0.0, 0.0));
  EXPECT_TRUE(still.current().identity());
  // Too few points in a frame, or learning off: nothing is added.
  VignetteEstimator few(Camera(), VignetteEstimatorOptions());
  VignetteSample s = Frame(&rng, -0.3, 0.0, 0.0, 0.3);
  s.log_ratio.resize(20);
  s.basis_difference.resize(20);
  few.Add(s);
  EXPECT_EQ(few.frames(), 0);
  VignetteEstimatorOptions off;
  off.enabled = false;
  VignetteEstimator disabled(Camera(), off);
  disabled.Add(Frame(&rng, -0.3, 0.0, 0.0, 0.3));
  EXPECT_EQ(disabled.frames(), 0);
}

}  // namespace
}  // namespace dslam::enode
