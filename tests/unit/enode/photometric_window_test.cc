// The windowed photometric bundle adjustment on exact renderings of a textured plane:
// perturbed poses and inverse depths move back towards the truth, brightness changes are
// absorbed by the affine parameters, fixed keyframes stay put.
#include "enode/window/photometric_window.h"

#include <cmath>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "window_scene.h"

namespace dslam::enode {
namespace {

using common::Rigid3d;
using testing::MakeScene;
using testing::Perturb;
using testing::Scene;

double TranslationError(const Scene& s) {
  double e = 0.0;
  for (size_t k = 0; k < s.kfs.size(); ++k)
    e = std::max(e, (s.kfs[k].world_from_kf.translation - s.truth[k].translation).norm());
  return e;
}

double DepthError(const Scene& s, bool refined) {
  double sum = 0.0;
  int count = 0;
  for (size_t k = 0; k < s.kfs.size(); ++k)
    for (const WindowPoint& p : s.kfs[k].points) {
      if (refined && !p.refined) continue;
      const double truth = s.inv_depth[k][p.y * s.camera.width + p.x];
      const double d = refined ? p.refined_inv_depth : p.inv_depth;
      sum += std::abs(d - truth) / truth;
      ++count;
    }
  return count > 0 ? sum / count : 1e9;
}

TEST(PhotometricWindow, SelectsSpreadPointsWithConfidentDepth) {
  Scene s = MakeScene(1, 1, 0.0);
  const std::vector<WindowPoint>& pts = s.kfs[0].points;
  WindowOptions opt;
  EXPECT_GT(static_cast<int>(pts.size()), opt.points_per_keyframe / 2);
  EXPECT_LE(static_cast<int>(pts.size()), 2 * opt.points_per_keyframe);
  // Spread: every quadrant of the image holds a share of the points.
  int quadrant[4] = {0, 0, 0, 0};
  for (const WindowPoint& p : pts) ++quadrant[(p.x < 160 ? 0 : 1) + (p.y < 120 ? 0 : 2)];
  for (int q : quadrant) EXPECT_GT(q, static_cast<int>(pts.size()) / 8);
  // No point without depth, none too uncertain.
  std::vector<float> var(s.inv_depth[0].size(), 1.f);  // sigma 1 >> 0.5 * d everywhere
  EXPECT_TRUE(SelectWindowPoints(*s.kfs[0].pyramid, s.inv_depth[0], var, opt).empty());
}

TEST(PhotometricWindow, PerturbedPosesAndDepthsMoveBackToTheTruth) {
  Scene s = MakeScene(5, 1, 0.05);
  std::mt19937 rng(3);
  for (size_t k = 1; k < s.kfs.size(); ++k)
    s.kfs[k].world_from_kf = Perturb(s.truth[k], 0.01, 0.004, &rng);
  const double trans_before = TranslationError(s);
  const double depth_before = DepthError(s, false);
  const Rigid3d fixed_before = s.kfs[0].world_from_kf;
  WindowOptions converge;
  converge.max_iterations = 20;  // to the optimum: what the solve can reach
  const WindowSummary sum = OptimiseWindow(s.camera, &s.kfs, converge);
  EXPECT_GT(sum.points, 1000);
  EXPECT_LT(sum.final_cost, sum.initial_cost);
  const double trans_after = TranslationError(s);
  const double depth_after = DepthError(s, true);
  EXPECT_LT(trans_after, 0.2 * trans_before) << trans_before << " -> " << trans_after;
  EXPECT_LT(trans_after, 0.002);  // 2 mm on a 0.5 m path at 3 m depth
  EXPECT_LT(depth_after, 0.4 * depth_before) << depth_before << " -> " << depth_after;
  EXPECT_EQ(s.kfs[0].world_from_kf.translation, fixed_before.translation);
  EXPECT_EQ(s.kfs[0].world_from_kf.rotation.coeffs(), fixed_before.rotation.coeffs());
  // Observed points are more certain than their prior.
  int tighter = 0, refined = 0;
  for (const WindowKeyframe& kf : s.kfs)
    for (const WindowPoint& p : kf.points)
      if (p.refined) {
        ++refined;
        if (p.refined_variance < p.variance) ++tighter;
      }
  EXPECT_EQ(tighter, refined);
}

// --window-max-gap: a point is observed only by keyframes that close to its host.
TEST(PhotometricWindow, TargetGapLimitsWhoObservesAPoint) {
  Scene all = MakeScene(5, 1, 0.05), near = MakeScene(5, 1, 0.05);
  WindowOptions gap;
  gap.max_target_gap = 1;
  const WindowSummary a = OptimiseWindow(all.camera, &all.kfs, WindowOptions());
  const WindowSummary n = OptimiseWindow(near.camera, &near.kfs, gap);
  EXPECT_LT(n.residual_blocks, a.residual_blocks);
  int most = 0, most_all = 0;
  for (size_t k = 0; k < near.kfs.size(); ++k) {
    for (const WindowPoint& p : near.kfs[k].points) most = std::max(most, p.observations);
    for (const WindowPoint& p : all.kfs[k].points) most_all = std::max(most_all, p.observations);
  }
  EXPECT_LE(most, 2);      // the keyframe before the host and the one after
  EXPECT_GT(most_all, 2);  // without the limit, more keyframes see it
  gap.max_target_gap = -1;
  EXPECT_FALSE(gap.Check());
}

TEST(PhotometricWindow, BrightnessChangeIsAbsorbedByTheAffineParameters) {
  Scene s = MakeScene(4, 1, 0.02, /*dark=*/2);
  std::mt19937 rng(5);
  for (size_t k = 1; k < s.kfs.size(); ++k)
    s.kfs[k].world_from_kf = Perturb(s.truth[k], 0.005, 0.002, &rng);
  OptimiseWindow(s.camera, &s.kfs, WindowOptions());
  // Keyframe 2 was rendered as 0.8 I + 10: mapping it onto the others needs a = 1 / 0.8,
  // b = -10 / 0.8.
  EXPECT_NEAR(std::exp(s.kfs[2].log_a), 1.25, 0.05);
  EXPECT_NEAR(s.kfs[2].b, -12.5, 3.0);
  EXPECT_NEAR(s.kfs[1].log_a, 0.0, 0.02);
  EXPECT_LT(TranslationError(s), 0.003);
}

TEST(PhotometricWindow, DeterministicAndNeedsAFixedKeyframe) {
  Scene a = MakeScene(3, 1, 0.05), b = MakeScene(3, 1, 0.05);
  OptimiseWindow(a.camera, &a.kfs, WindowOptions());
  OptimiseWindow(b.camera, &b.kfs, WindowOptions());
  for (size_t k = 0; k < a.kfs.size(); ++k) {
    EXPECT_EQ(a.kfs[k].world_from_kf.translation, b.kfs[k].world_from_kf.translation);
    for (size_t i = 0; i < a.kfs[k].points.size(); ++i)
      EXPECT_EQ(a.kfs[k].points[i].refined_inv_depth, b.kfs[k].points[i].refined_inv_depth);
  }
  Scene free_scene = MakeScene(3, 0, 0.05);
  const WindowSummary sum = OptimiseWindow(free_scene.camera, &free_scene.kfs, WindowOptions());
  EXPECT_EQ(sum.points, 0);  // no gauge: nothing is solved
}

}  // namespace
}  // namespace dslam::enode
