#include <random>

#include <gtest/gtest.h>

#include "common/geometry/rigid3.h"
#include "common/geometry/sim3.h"
#include "common/geometry/umeyama.h"

namespace dslam::common {
namespace {

Sim3d RandomSim3(std::mt19937& rng, double angle_scale = 1.0) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector7d v;
  for (int i = 0; i < 7; ++i) v(i) = n(rng);
  v.segment<3>(3) *= angle_scale;
  v(6) *= 0.5;
  return Sim3d::Exp(v);
}

TEST(Sim3, IdentityActsAsIdentity) {
  const Sim3d id;
  const Eigen::Vector3d x(1, -2, 3);
  EXPECT_TRUE((id * x).isApprox(x));
  EXPECT_NEAR(id.Log().norm(), 0.0, 1e-15);
}

TEST(Sim3, ExpLogRoundTrip) {
  std::mt19937 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Sim3d s = RandomSim3(rng);
    const Sim3d back = Sim3d::Exp(s.Log());
    EXPECT_TRUE(back.ToMatrix().isApprox(s.ToMatrix(), 1e-9)) << i;
  }
}

TEST(Sim3, ExpLogNearZeroAngleAndScale) {
  for (double eps : {1e-3, 1e-6, 1e-9, 0.0}) {
    Vector7d v;
    v << 0.3, -0.2, 0.1, eps, -eps, 0.5 * eps, eps;
    const Vector7d back = Sim3d::Exp(v).Log();
    EXPECT_TRUE(back.isApprox(v, 1e-8) || (back - v).norm() < 1e-12) << eps;
  }
}

TEST(Sim3, CompositionMatchesMatrices) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 100; ++i) {
    const Sim3d a = RandomSim3(rng), b = RandomSim3(rng);
    EXPECT_TRUE((a * b).ToMatrix().isApprox(a.ToMatrix() * b.ToMatrix(), 1e-9));
    EXPECT_TRUE(a.Inverse().ToMatrix().isApprox(a.ToMatrix().inverse(), 1e-9));
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const Eigen::Vector4d xh = a.ToMatrix() * x.homogeneous();
    EXPECT_TRUE((a * x).isApprox(xh.head<3>(), 1e-9));
    EXPECT_TRUE(Sim3d::FromMatrix(a.ToMatrix()).ToMatrix().isApprox(a.ToMatrix(), 1e-9));
  }
}

TEST(Rigid3, ExpLogAndComposition) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    Eigen::Matrix<double, 6, 1> v;
    for (int k = 0; k < 6; ++k) v(k) = n(rng);
    if (v.tail<3>().norm() > 3.0) v.tail<3>() *= 3.0 / v.tail<3>().norm();  // principal branch
    const Rigid3d t = Rigid3d::Exp(v);
    EXPECT_TRUE(t.Log().isApprox(v, 1e-9)) << i;
    EXPECT_TRUE(Rigid3d::Exp(t.Log()).ToMatrix().isApprox(t.ToMatrix(), 1e-9)) << i;
    const Rigid3d u = Rigid3d::Exp(-0.5 * v);
    EXPECT_TRUE((t * u).ToMatrix().isApprox(t.ToMatrix() * u.ToMatrix(), 1e-9));
    EXPECT_TRUE((t * t.Inverse()).ToMatrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
  }
}

TEST(Rigid3, ExpOfPureTranslationIsTranslation) {
  Eigen::Matrix<double, 6, 1> v;
  v << 1, 2, 3, 0, 0, 0;
  EXPECT_TRUE(Rigid3d::Exp(v).translation.isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST(Umeyama, RecoversKnownSim3) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const Sim3d truth = RandomSim3(rng);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    src.push_back(x);
    dst.push_back(truth * x);
  }
  auto est = AlignUmeyama(src, dst, true);
  ASSERT_TRUE(est.ok()) << est.message();
  EXPECT_TRUE(est->ToMatrix().isApprox(truth.ToMatrix(), 1e-9));
  auto rigid = AlignUmeyama(src, dst, false);
  ASSERT_TRUE(rigid.ok());
  EXPECT_DOUBLE_EQ(rigid->scale, 1.0);
}

TEST(Umeyama, RejectsDegenerateInput) {
  std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(AlignUmeyama(two, two, true).ok());
  std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 1, 1));
  EXPECT_FALSE(AlignUmeyama(same, same, true).ok());
}

TEST(Umeyama, WeightedEqualWeightsMatchUnweightedOnNoisyPoints) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0.0, 0.01);
  const Sim3d truth = RandomSim3(rng);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    src.push_back(x);
    dst.push_back(truth * x + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  for (bool scale : {true, false}) {
    auto plain = AlignUmeyama(src, dst, scale);
    auto weighted = AlignUmeyamaWeighted(src, dst, std::vector<double>(src.size(), 2.5), scale);
    ASSERT_TRUE(plain.ok() && weighted.ok());
    EXPECT_TRUE(weighted->ToMatrix().isApprox(plain->ToMatrix(), 1e-9));
  }
}

TEST(Umeyama, WeightedIgnoresZeroWeightOutliersAndDownweightsNoisyPairs) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Sim3d truth = RandomSim3(rng);
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<double> w;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    // Every third pair is 100x noisier; its weight says so (inverse variance).
    const double sigma = i % 3 == 0 ? 0.1 : 0.001;
    src.push_back(x);
    dst.push_back(truth * x + sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    w.push_back(1.0 / (sigma * sigma));
  }
  src.push_back({0, 0, 0});  // a gross outlier with no weight
  dst.push_back({50, 50, 50});
  w.push_back(0.0);
  auto weighted = AlignUmeyamaWeighted(src, dst, w, true);
  ASSERT_TRUE(weighted.ok()) << weighted.message();
  src.pop_back();
  dst.pop_back();
  auto plain = AlignUmeyama(src, dst, true);
  ASSERT_TRUE(plain.ok());
  auto error = [&](const Sim3d& s) {
    double e = 0;
    for (const Eigen::Vector3d& x : src) e = std::max(e, (s * x - truth * x).norm());
    return e;
  };
  EXPECT_LT(error(*weighted), 2e-3);
  EXPECT_LT(error(*weighted), 0.5 * error(*plain));
}

TEST(Umeyama, WeightedRejectsBadWeights) {
  std::vector<Eigen::Vector3d> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  EXPECT_FALSE(AlignUmeyamaWeighted(p, p, {1, 1, 0, 0}, true).ok());   // 2 weighted pairs
  EXPECT_FALSE(AlignUmeyamaWeighted(p, p, {1, 1, 1, -1}, true).ok());  // negative
  EXPECT_FALSE(AlignUmeyamaWeighted(p, p, {1, 1, 1}, true).ok());      // size
  EXPECT_TRUE(AlignUmeyamaWeighted(p, p, {1, 1, 1, 0}, true).ok());
}

}  // namespace
}  // namespace dslam::common
