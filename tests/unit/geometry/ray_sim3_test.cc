#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/geometry/ray_sim3.h"
#include "common/geometry/umeyama.h"

namespace dslam::common {
namespace {

// A camera at `centre` looking at `target` (z ahead, y down as far as the up vector allows).
Sim3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x, y, z;
  return Sim3d(Eigen::Quaterniond(r), centre, 1.0);
}

double Degrees(const Sim3d& a, const Sim3d& b) { return RotationAngle(a.rotation.conjugate() * b.rotation) * 180.0 / M_PI; }

// Two maps with a keyframe pair each looking at one table-sized patch from viewpoints 25 deg
// apart, each map in its own frame and scale; every point reconstructed with a depth error
// of `depth_noise` (relative) along its keyframe's ray and a small bearing error.
struct TwoMaps {
  Sim3d world_from_map_a, world_from_map_b;
  std::vector<RayPointPair> pairs;
  std::vector<Eigen::Vector3d> in_map_a, in_map_b;  // the same points, for a 3D fit
  Eigen::Vector3d centroid_in_map_a = Eigen::Vector3d::Zero();

  TwoMaps(std::mt19937* rng, double depth_noise, int points, double bearing_noise = 0.001) {
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto random_sim3 = [&](double s) {
      Vector7d v;
      for (int i = 0; i < 6; ++i) v(i) = 0.5 * g(*rng);
      v(6) = std::log(s);
      return Sim3d::Exp(v);
    };
    world_from_map_a = random_sim3(0.7);
    world_from_map_b = random_sim3(1.6);
    const Eigen::Vector3d target(0, 0, 0);
    const Sim3d world_from_cams[4] = {
        LookAt({-0.2, -1.5, 0.8}, target), LookAt({0.1, -1.5, 0.8}, target),  // map a
        LookAt({0.6, -1.3, 0.9}, target), LookAt({0.8, -1.1, 0.9}, target)};  // map b, 25 deg round
    for (int i = 0; i < points; ++i) {
      const Eigen::Vector3d x(0.5 * u(*rng), 0.3 * u(*rng), 0.1 * u(*rng));  // a table top
      const int ka = i % 2, kb = 2 + (i / 2) % 2;
      auto observe = [&](const Sim3d& world_from_cam) {
        Eigen::Vector3d in_cam = world_from_cam.Inverse() * x;
        const Eigen::Vector3d bearing = (in_cam.normalized() + bearing_noise * Eigen::Vector3d(g(*rng), g(*rng), g(*rng))).normalized();
        return Eigen::Vector3d(in_cam.norm() * (1.0 + depth_noise * g(*rng)) * bearing);
      };
      RayPointPair p;
      // Keyframe poses in each map's own frame and scale (Sim(3)), points in camera units.
      p.map_a_from_kf_a = world_from_map_a.Inverse() * world_from_cams[ka];
      p.map_b_from_kf_b = world_from_map_b.Inverse() * world_from_cams[kb];
      p.in_kf_a = observe(world_from_cams[ka]);
      p.in_kf_b = observe(world_from_cams[kb]);
      p.sigma_a = depth_noise * p.in_kf_a.norm();
      p.sigma_b = depth_noise * p.in_kf_b.norm();
      pairs.push_back(p);
      in_map_a.push_back(p.map_a_from_kf_a * p.in_kf_a);
      in_map_b.push_back(p.map_b_from_kf_b * p.in_kf_b);
      centroid_in_map_a += world_from_map_a.Inverse() * x;
    }
    centroid_in_map_a /= points;
  }

  Sim3d Truth() const { return world_from_map_a.Inverse() * world_from_map_b; }
  // How far an estimate carries the points' centroid from where the truth does (map a units).
  double Offset(const Sim3d& a_from_b) const {
    const Eigen::Vector3d c = Truth().Inverse() * centroid_in_map_a;
    return (a_from_b * c - centroid_in_map_a).norm();
  }
};

TEST(RefineSim3OnRays, ExactPointsGiveTheTrueTransformFromAPerturbedStart) {
  std::mt19937 rng(3);
  TwoMaps maps(&rng, 0.0, 200, 0.0);
  for (RayPointPair& p : maps.pairs) {
    p.sigma_a = 0.01 * p.in_kf_a.norm();
    p.sigma_b = 0.01 * p.in_kf_b.norm();
  }
  Vector7d v;
  v << 0.02, -0.01, 0.03, 0.03, -0.02, 0.01, 0.05;
  const Sim3d start = Sim3d::Exp(v) * maps.Truth();
  auto refined = RefineSim3OnRays(maps.pairs, start);
  ASSERT_TRUE(refined.ok()) << refined.status().message();
  EXPECT_LT(Degrees(*refined, maps.Truth()), 0.01);
  EXPECT_LT(std::abs(refined->scale / maps.Truth().scale - 1.0), 1e-4);
  EXPECT_LT(maps.Offset(*refined), 1e-4);
}

// Depth errors of a few percent, as a semi-dense depth filter leaves them: the 3D fit tilts,
// the fit on the rays much less (the property the mnode's merges rely on). Over these
// configurations the refinement reaches the minimum of its cost (the same from the truth),
// on average 0.55 x the 3D fit's rotation error.
TEST(RefineSim3OnRays, DepthErrorsTiltAThreeDFitMoreThanTheRefinement) {
  std::mt19937 rng(11);
  double fit_deg = 0, refined_deg = 0, fit_offset = 0, refined_offset = 0;
  constexpr int kTrials = 20;
  for (int t = 0; t < kTrials; ++t) {
    TwoMaps maps(&rng, 0.04, 60);
    auto fit = AlignUmeyama(maps.in_map_b, maps.in_map_a, true);
    ASSERT_TRUE(fit.ok());
    auto refined = RefineSim3OnRays(maps.pairs, *fit);
    ASSERT_TRUE(refined.ok()) << refined.status().message();
    fit_deg += Degrees(*fit, maps.Truth()) / kTrials;
    refined_deg += Degrees(*refined, maps.Truth()) / kTrials;
    fit_offset += maps.Offset(*fit) / kTrials;
    refined_offset += maps.Offset(*refined) / kTrials;
  }
  EXPECT_LT(refined_deg, 0.7 * fit_deg) << "3D fit " << fit_deg << " deg, refined " << refined_deg;
  // The offset at the points' centroid (mostly scale) is about the same either way.
  EXPECT_LT(refined_offset, 1.5 * fit_offset) << "3D fit " << fit_offset << ", refined " << refined_offset;
}

// Keyframes of a high-resolution camera (bearings to 0.0005, a pixel at a 2000 px focal
// length): pairs that carry their own bearing deviation are weighed by it, and the fit is
// closer than with the default (a pixel at 640x480), which trusts the bearings 4x too little
// against the depths.
TEST(RefineSim3OnRays, EachPairsBearingDeviationIsUsed) {
  std::mt19937 rng(17);
  double default_deg = 0, own_deg = 0;
  constexpr int kTrials = 20;
  for (int t = 0; t < kTrials; ++t) {
    TwoMaps maps(&rng, 0.03, 60, 0.0005);
    auto fit = AlignUmeyama(maps.in_map_b, maps.in_map_a, true);
    ASSERT_TRUE(fit.ok());
    auto with_default = RefineSim3OnRays(maps.pairs, *fit);
    std::vector<RayPointPair> own = maps.pairs;
    for (RayPointPair& p : own) p.bearing_a = p.bearing_b = 0.0005;
    auto with_own = RefineSim3OnRays(own, *fit);
    ASSERT_TRUE(with_default.ok() && with_own.ok());
    default_deg += Degrees(*with_default, maps.Truth()) / kTrials;
    own_deg += Degrees(*with_own, maps.Truth()) / kTrials;
  }
  EXPECT_LT(own_deg, 0.8 * default_deg) << "default bearing " << default_deg << " deg, own " << own_deg;
}

TEST(RefineSim3OnRays, GrossDepthOutliersDoNotCarryTheFit) {
  std::mt19937 rng(5);
  TwoMaps maps(&rng, 0.02, 200);
  auto clean = RefineSim3OnRays(maps.pairs, maps.Truth());
  ASSERT_TRUE(clean.ok());
  // One pair in seven gets a depth in keyframe a 20-50 % off, with its sigma unchanged.
  std::vector<RayPointPair> corrupted = maps.pairs;
  for (size_t i = 0; i < corrupted.size(); i += 7) corrupted[i].in_kf_a *= i % 2 ? 1.2 + 0.3 * (i % 5) / 4 : 0.8 - 0.3 * (i % 5) / 4;
  auto refined = RefineSim3OnRays(corrupted, maps.Truth());
  ASSERT_TRUE(refined.ok());
  EXPECT_LT(Degrees(*refined, *clean), 0.3);
  EXPECT_LT((refined->Inverse() * *clean).translation.norm(), 0.01);
}

TEST(RefineSim3OnRays, RefusesTooFewPointsOrNoKnownDepthDeviation) {
  std::mt19937 rng(2);
  TwoMaps maps(&rng, 0.02, 3);
  EXPECT_FALSE(RefineSim3OnRays(maps.pairs, maps.Truth()).ok());
  TwoMaps more(&rng, 0.02, 50);
  for (RayPointPair& p : more.pairs) p.sigma_b = 0;
  EXPECT_FALSE(RefineSim3OnRays(more.pairs, more.Truth()).ok());
  more.pairs[7].sigma_b = 0.01;  // one known deviation gives every point of that side one
  EXPECT_TRUE(RefineSim3OnRays(more.pairs, more.Truth()).ok());
}

}  // namespace
}  // namespace dslam::common
