#include "common/features/ransac_sim3.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

namespace dslam::common {
namespace {

struct Correspondences {
  std::vector<Eigen::Vector3d> a, b;
  std::vector<int> true_inliers;
};

const Sim3d kBFromA(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized())),
                    Eigen::Vector3d(0.4, -1.2, 3.0), 2.5);

// Points in front of camera a (depth 1..6); b = kBFromA * a with relative noise; a fraction
// of b replaced by random points in b's view volume.
Correspondences Make(int n, double outlier_fraction, double relative_noise, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Correspondences c;
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  const int n_out = static_cast<int>(outlier_fraction * n);
  std::vector<bool> is_outlier(n, false);
  for (int i = 0; i < n_out; ++i) is_outlier[order[i]] = true;
  for (int i = 0; i < n; ++i) {
    const double z = 3.5 + 2.5 * u(rng);
    const Eigen::Vector3d pa(z * 0.6 * u(rng), z * 0.45 * u(rng), z);
    Eigen::Vector3d pb = kBFromA * pa;
    if (is_outlier[i]) {
      pb = kBFromA * Eigen::Vector3d(3.5 * u(rng), 2.5 * u(rng), 3.5 + 2.5 * u(rng));
    } else {
      pb += relative_noise * pb.norm() * Eigen::Vector3d(g(rng), g(rng), g(rng));
      c.true_inliers.push_back(i);
    }
    c.a.push_back(pa);
    c.b.push_back(pb);
  }
  return c;
}

double TranslationError(const Sim3d& x) { return (x.translation - kBFromA.translation).norm(); }

TEST(RansacSim3, RecoversKnownSim3NoiseFreeWith40PercentOutliers) {
  const Correspondences c = Make(200, 0.4, 0.0, 1);
  RansacSim3Options options;
  options.relative_threshold = 0.01;
  const Result<RansacSim3Result> r = EstimateSim3Ransac(c.a, c.b, options);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->inliers, c.true_inliers);
  EXPECT_LT(RotationAngle(r->b_from_a.rotation * kBFromA.rotation.conjugate()), 1e-6);
  EXPECT_LT(TranslationError(r->b_from_a), 1e-6);
  EXPECT_NEAR(r->b_from_a.scale, kBFromA.scale, 1e-6);
  EXPECT_LT(r->rms_relative_error, 1e-6);
}

TEST(RansacSim3, BoundedErrorWithNoise) {
  const Correspondences c = Make(300, 0.4, 0.005, 2);
  RansacSim3Options options;
  options.relative_threshold = 0.03;
  const Result<RansacSim3Result> r = EstimateSim3Ransac(c.a, c.b, options);
  ASSERT_TRUE(r.ok()) << r.message();
  // Nearly every true inlier found, almost no outlier accepted.
  std::vector<int> common_idx;
  std::set_intersection(r->inliers.begin(), r->inliers.end(), c.true_inliers.begin(),
                        c.true_inliers.end(), std::back_inserter(common_idx));
  EXPECT_GE(common_idx.size(), 0.95 * c.true_inliers.size());
  EXPECT_LE(r->inliers.size() - common_idx.size(), 3u);
  EXPECT_LT(RotationAngle(r->b_from_a.rotation * kBFromA.rotation.conjugate()), 0.005);
  EXPECT_LT(TranslationError(r->b_from_a), 0.05);
  EXPECT_NEAR(r->b_from_a.scale, kBFromA.scale, 0.01 * kBFromA.scale);
}

TEST(RansacSim3, DeterministicForAFixedSeed) {
  const Correspondences c = Make(150, 0.5, 0.003, 3);
  RansacSim3Options options;
  options.relative_threshold = 0.03;
  const Result<RansacSim3Result> r1 = EstimateSim3Ransac(c.a, c.b, options);
  const Result<RansacSim3Result> r2 = EstimateSim3Ransac(c.a, c.b, options);
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_EQ(r1->inliers, r2->inliers);
  EXPECT_EQ(r1->iterations, r2->iterations);
  EXPECT_EQ(r1->b_from_a.translation, r2->b_from_a.translation);
}

TEST(RansacSim3, Se3ModeKeepsUnitScale) {
  Correspondences c = Make(100, 0.3, 0.0, 4);
  const Sim3d b_from_a_rigid(kBFromA.rotation, kBFromA.translation, 1.0);
  for (size_t i = 0; i < c.a.size(); ++i) c.b[i] = b_from_a_rigid * c.a[i];
  RansacSim3Options options;
  options.estimate_scale = false;
  const Result<RansacSim3Result> r = EstimateSim3Ransac(c.a, c.b, options);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->b_from_a.scale, 1.0);
  EXPECT_EQ(r->inliers.size(), c.a.size());
}

TEST(RansacSim3, FailsOnUnrelatedPoints) {
  const Correspondences c = Make(100, 1.0, 0.0, 5);
  RansacSim3Options options;
  options.relative_threshold = 0.01;
  options.min_inliers = 10;
  EXPECT_FALSE(EstimateSim3Ransac(c.a, c.b, options).ok());
}

TEST(RansacSim3, RejectsBadInput) {
  const Correspondences c = Make(10, 0.0, 0.0, 6);
  std::vector<Eigen::Vector3d> shorter(c.b.begin(), c.b.end() - 1);
  EXPECT_FALSE(EstimateSim3Ransac(c.a, shorter, {}).ok());
  RansacSim3Options few;
  few.min_inliers = 12;
  EXPECT_FALSE(EstimateSim3Ransac(c.a, c.b, few).ok());  // 10 < min_inliers
  RansacSim3Options bad;
  bad.confidence = 1.0;
  EXPECT_FALSE(bad.Check().ok());
}

}  // namespace
}  // namespace dslam::common
