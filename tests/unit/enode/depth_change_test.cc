#include "enode/window/depth_change.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace dslam::enode {
namespace {

constexpr int kWidth = 640, kHeight = 480;

// Points on a grid over the image, inverse depths 0.2-2, each refined by the planted field
// exp(c0 + c1 xn + c2 yn + c3 log(d / 0.63)) with noise of `noise` (log units) and the
// posterior variance that noise implies.
std::vector<WindowPoint> Planted(const double (&c)[4], double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> log_d(std::log(0.2), std::log(2.0));
  std::vector<WindowPoint> points;
  for (int y = 20; y < kHeight; y += 40)
    for (int x = 20; x < kWidth; x += 40) {
      WindowPoint p;
      p.x = x;
      p.y = y;
      p.inv_depth = std::exp(log_d(rng));
      p.variance = 0.01 * p.inv_depth * p.inv_depth;
      const double xn = (x - 0.5 * kWidth) / (0.5 * kWidth), yn = (y - 0.5 * kHeight) / (0.5 * kHeight);
      const double l = c[0] + c[1] * xn + c[2] * yn + c[3] * std::log(p.inv_depth / 0.63);
      p.refined_inv_depth = p.inv_depth * std::exp(l + noise * n01(rng));
      p.refined_variance = noise * noise * p.refined_inv_depth * p.refined_inv_depth;
      p.refined = true;
      points.push_back(p);
    }
  return points;
}

TEST(DepthChange, RecoversAFieldOverTheImageAndTheDepthDespiteOutliers) {
  const double c[4] = {0.01, 0.02, -0.015, 0.01};
  std::vector<WindowPoint> points = Planted(c, 0.002, 1);
  ASSERT_EQ(points.size(), 192u);
  // A tenth of the points way off (occlusions, moving objects): left out by the MAD test.
  for (size_t i = 0; i < points.size(); i += 10) points[i].refined_inv_depth *= 1.5;
  const DepthChange change = DepthChange::Fit(points, kWidth, kHeight);
  ASSERT_TRUE(change.fitted());
  // The field at every pixel and depth, against the planted one (the fitted log-depth
  // term is centred at the points' median depth instead of 0.63: the same field).
  for (int y = 0; y < kHeight; y += 60)
    for (int x = 0; x < kWidth; x += 80)
      for (double d : {0.25, 0.6, 1.8}) {
        const double xn = (x - 0.5 * kWidth) / (0.5 * kWidth), yn = (y - 0.5 * kHeight) / (0.5 * kHeight);
        const double planted = std::exp(c[0] + c[1] * xn + c[2] * yn + c[3] * std::log(d / 0.63));
        EXPECT_NEAR(change.At(x, y, d), planted, 1.5e-3) << x << " " << y << " " << d;
      }
  // One factor for every pixel would be off by 3-4 % in a corner.
  const DepthChange median = DepthChange::Median(points);
  EXPECT_FALSE(median.fitted());
  EXPECT_GT(std::abs(median.At(kWidth - 1, 0, 1.8) - change.At(kWidth - 1, 0, 1.8)), 0.03);
}

TEST(DepthChange, WeakInformationKeepsTheSlopesNearZero) {
  // The solve knew little about these points (their posterior as wide as a pan leaves it):
  // the slopes' prior wins and the field is nearly one factor.
  const double c[4] = {0.01, 0.05, 0.05, 0.05};
  std::vector<WindowPoint> points = Planted(c, 0.002, 2);
  for (WindowPoint& p : points) p.refined_variance = 10.0 * p.refined_inv_depth * p.refined_inv_depth;
  const DepthChange change = DepthChange::Fit(points, kWidth, kHeight);
  ASSERT_TRUE(change.fitted());
  for (int k = 1; k < 4; ++k) EXPECT_LT(std::abs(change.coefficients()[k]), 0.005) << k;
  EXPECT_NEAR(change.At(320, 240, 0.63), std::exp(0.01), 0.01);
}

TEST(DepthChange, FewPointsOrNoneRefinedGiveTheMedianChange) {
  const double c[4] = {0.03, 0.02, 0.02, 0.0};
  std::vector<WindowPoint> points = Planted(c, 0.001, 3);
  points.resize(30);  // below min_points
  const DepthChange few = DepthChange::Fit(points, kWidth, kHeight);
  EXPECT_FALSE(few.fitted());
  EXPECT_DOUBLE_EQ(few.At(0, 0, 0.5), few.median());
  EXPECT_DOUBLE_EQ(few.At(600, 400, 1.5), few.median());
  std::vector<double> ratios;
  for (const WindowPoint& p : points) ratios.push_back(p.refined_inv_depth / p.inv_depth);
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  EXPECT_DOUBLE_EQ(few.median(), ratios[ratios.size() / 2]);

  for (WindowPoint& p : points) p.refined = false;
  const DepthChange none = DepthChange::Fit(points, kWidth, kHeight);
  EXPECT_FALSE(none.fitted());
  EXPECT_DOUBLE_EQ(none.At(100, 100, 1.0), 1.0);
}

TEST(DepthChange, PixelsWithoutDepthGetTheCentreFactor) {
  const double c[4] = {0.02, 0.03, 0.0, 0.02};
  const DepthChange change = DepthChange::Fit(Planted(c, 0.001, 4), kWidth, kHeight);
  ASSERT_TRUE(change.fitted());
  EXPECT_NEAR(change.At(0, 0, 0.0), std::exp(change.coefficients()[0]), 1e-12);
  EXPECT_TRUE(std::isfinite(change.At(0, 0, -1.0)));
}

}  // namespace
}  // namespace dslam::enode
