#include <map>
#include <random>

#include <gtest/gtest.h>

#include "mnode/fusion_graph/fusion_graph.h"

namespace dslam::mnode {
namespace {

using common::KeyframeId;
using common::Sim3d;

// A world with known keyframe poses per node; node n's map relates to the world by
// world_from_map[n].
struct World {
  std::map<uint32_t, Sim3d> world_from_map;
  std::map<uint64_t, Sim3d> map_from_kf;
  std::mt19937 rng{42};

  FusionGraph::PoseLookup Lookup() const {
    return [this](KeyframeId id) -> std::optional<Sim3d> {
      auto it = map_from_kf.find(id.Packed());
      if (it == map_from_kf.end()) return std::nullopt;
      return it->second;
    };
  }

  // An overlap between keyframe a and b seeing `n` common world points, with `matches`.
  KeyframeOverlap Overlap(KeyframeId a, KeyframeId b, int n, int matches, double noise = 0.0) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::normal_distribution<double> g(0.0, noise > 0 ? noise : 1.0);
    KeyframeOverlap o;
    o.a = a;
    o.b = b;
    o.matches = matches;
    o.inliers = n;
    const Sim3d world_from_a = world_from_map[a.node] * map_from_kf[a.Packed()];
    const Sim3d world_from_b = world_from_map[b.node] * map_from_kf[b.Packed()];
    o.a_from_b = world_from_a.Inverse() * world_from_b;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d x(u(rng), u(rng), 2.0 + u(rng));
      if (noise > 0) x += Eigen::Vector3d(g(rng), g(rng), g(rng));
      o.points_in_a.push_back(world_from_a.Inverse() * x);
      o.points_in_b.push_back(world_from_b.Inverse() * x);
    }
    return o;
  }

  void AddKeyframe(KeyframeId id) {
    std::normal_distribution<double> g(0.0, 0.3);
    common::Vector7d v;
    for (int i = 0; i < 7; ++i) v(i) = g(rng);
    map_from_kf[id.Packed()] = Sim3d::Exp(v);
  }
};

// Options with threshold m that treat every keyframe alike (the tests' keyframes are 0-4).
FusionGraphOptions Threshold(int m) {
  FusionGraphOptions o;
  o.merge_threshold = m;
  o.young_keyframes = 0;
  return o;
}

World MakeWorld(int nodes) {
  World w;
  std::normal_distribution<double> g(0.0, 1.0);
  for (int n = 1; n <= nodes; ++n) {
    common::Vector7d v;
    for (int i = 0; i < 7; ++i) v(i) = g(w.rng);
    w.world_from_map[n] = Sim3d::Exp(v);
    for (uint32_t k = 0; k < 5; ++k) w.AddKeyframe({static_cast<uint32_t>(n), k});
  }
  return w;
}

TEST(FusionGraph, MergesOnlyAboveThresholdAndRecoversTheMapTransform) {
  World w = MakeWorld(2);
  FusionGraph g(Threshold(120));
  g.AddOverlap(w.Overlap({1, 0}, {2, 3}, 30, 60));
  g.AddOverlap(w.Overlap({1, 1}, {2, 4}, 30, 60));
  EXPECT_EQ(g.Weight(1, 2), 120);
  EXPECT_FALSE(g.NextMerge(w.Lookup()).has_value());  // needs c > m
  g.AddOverlap(w.Overlap({2, 2}, {1, 2}, 20, 15));
  auto d = g.NextMerge(w.Lookup());
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->node_a, 1u);
  EXPECT_EQ(d->node_b, 2u);
  EXPECT_EQ(d->weight, 135);
  EXPECT_EQ(d->overlaps.size(), 3u);
  const Sim3d truth = w.world_from_map[1].Inverse() * w.world_from_map[2];
  EXPECT_TRUE(d->map_a_from_map_b.ToMatrix().isApprox(truth.ToMatrix(), 1e-6));
  // Never twice.
  g.AddOverlap(w.Overlap({1, 3}, {2, 0}, 30, 500));
  EXPECT_FALSE(g.NextMerge(w.Lookup()).has_value());
}

TEST(FusionGraph, HeaviestEdgeFirstAndChainsAreNotRemerged) {
  World w = MakeWorld(3);
  FusionGraph g(Threshold(100));
  g.AddOverlap(w.Overlap({1, 0}, {2, 0}, 10, 150));  // 1-2: 150
  g.AddOverlap(w.Overlap({2, 1}, {3, 1}, 10, 300));  // 2-3: 300
  g.AddOverlap(w.Overlap({1, 2}, {3, 2}, 10, 200));  // 1-3: 200
  auto first = g.NextMerge(w.Lookup());
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->node_a, 2u);
  EXPECT_EQ(first->node_b, 3u);
  auto second = g.NextMerge(w.Lookup());
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->node_a, 1u);
  EXPECT_EQ(second->node_b, 3u);
  // 1-2 are now joined through 3: no third merge.
  EXPECT_TRUE(g.Joined(1, 2));
  EXPECT_FALSE(g.NextMerge(w.Lookup()).has_value());
}

TEST(FusionGraph, LighterMapGoesToTheHeavierNode) {
  World w = MakeWorld(2);
  FusionGraph g(Threshold(10));
  g.SetNodeSize(1, 40);
  g.SetNodeSize(2, 90);
  g.AddOverlap(w.Overlap({1, 0}, {2, 0}, 10, 50));
  auto d = g.NextMerge(w.Lookup());
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->receiver, 2u);
}

TEST(FusionGraph, RobustToAnOverlapWithAWrongPose) {
  World w = MakeWorld(2);
  FusionGraph g(Threshold(10));
  for (uint32_t k = 0; k < 4; ++k) g.AddOverlap(w.Overlap({1, k}, {2, k}, 25, 30, 0.002));
  // One overlap whose keyframe pose in the pose graph is badly off.
  auto bad = w.Overlap({1, 4}, {2, 4}, 25, 30);
  w.map_from_kf[KeyframeId{1, 4}.Packed()] =
      w.map_from_kf[KeyframeId{1, 4}.Packed()] * Sim3d(Eigen::Quaterniond::Identity(),
                                                        Eigen::Vector3d(0.8, 0, 0), 1.0);
  g.AddOverlap(bad);
  auto d = g.NextMerge(w.Lookup());
  ASSERT_TRUE(d.has_value());
  const Sim3d truth = w.world_from_map[1].Inverse() * w.world_from_map[2];
  const Sim3d err = truth.Inverse() * d->map_a_from_map_b;
  EXPECT_LT(common::RotationAngle(err.rotation) * 180 / M_PI, 0.5);
  EXPECT_LT(std::abs(std::log(err.scale)), 0.01);
  EXPECT_LT(d->inlier_points, 125);  // the bad overlap's points were left out
}

// Early keyframes' depth is less certain (and biased): their points carry larger depth
// sigmas, and the map transform weighs them down.
TEST(FusionGraph, UncertainDepthsWeighLessInTheMapTransform) {
  auto error_of = [](bool with_sigmas) {
    World w = MakeWorld(2);
    FusionGraph g(Threshold(10));
    std::normal_distribution<double> n(0.0, 1.0);
    for (uint32_t k = 0; k < 4; ++k) {
      KeyframeOverlap o = w.Overlap({1, k}, {2, k}, 25, 30);
      // Keyframes 2:0 and 2:1 have depths 6% too large; 2:2 and 2:3 are 0.2% accurate.
      const double sigma_rel = k < 2 ? 0.06 : 0.002;
      for (size_t i = 0; i < o.points_in_b.size(); ++i) {
        Eigen::Vector3d& p = o.points_in_b[i];
        const double z = p.z();
        p *= k < 2 ? 1.06 : 1.0 + sigma_rel * n(w.rng);
        o.sigma_a.push_back(with_sigmas ? 0.002 * o.points_in_a[i].z() : 0.0);
        o.sigma_b.push_back(with_sigmas ? sigma_rel * z : 0.0);
      }
      g.AddOverlap(o);
    }
    auto d = g.NextMerge(w.Lookup());
    EXPECT_TRUE(d.has_value());
    if (!d) return 1e9;
    const Sim3d truth = w.world_from_map[1].Inverse() * w.world_from_map[2];
    const Sim3d err = truth.Inverse() * d->map_a_from_map_b;
    return std::abs(std::log(err.scale));
  };
  const double weighted = error_of(true), unweighted = error_of(false);
  EXPECT_LT(weighted, 0.01);
  EXPECT_LT(weighted, 0.5 * unweighted) << "unweighted scale error " << unweighted;
}

// Monocular depth errors lie along the keyframes' rays: the transform refined with that
// (FusionGraphOptions::ray_refit) tilts less than the 3D fit alone.
TEST(FusionGraph, DepthErrorsAlongTheRaysTiltTheRayRefitLess) {
  auto rotation_error = [](bool ray_refit, uint32_t seed) {
    World w = MakeWorld(2);
    w.rng.seed(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    // Keyframes in the world looking along +z from near the origin, 0.4 m apart across the
    // two maps; each map in its own frame (MakeWorld's world_from_map).
    for (uint32_t node = 1; node <= 2; ++node)
      for (uint32_t k = 0; k < 2; ++k) {
        const Sim3d world_from_kf(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * u(w.rng), Eigen::Vector3d::UnitY())),
                                  Eigen::Vector3d((node == 1 ? -0.2 : 0.2) + 0.1 * k, 0.05 * u(w.rng), 0.0), 1.0);
        w.map_from_kf[KeyframeId{node, k}.Packed()] = w.world_from_map[node].Inverse() * world_from_kf;
      }
    FusionGraphOptions options = Threshold(10);
    options.ray_refit = ray_refit;
    FusionGraph g(options);
    for (uint32_t k = 0; k < 2; ++k) {
      KeyframeOverlap o;
      o.a = {1, k};
      o.b = {2, k};
      o.matches = 40;
      o.inliers = 40;
      const Sim3d world_from_a = w.world_from_map[1] * w.map_from_kf[o.a.Packed()];
      const Sim3d world_from_b = w.world_from_map[2] * w.map_from_kf[o.b.Packed()];
      for (int i = 0; i < 40; ++i) {
        const Eigen::Vector3d x(0.6 * u(w.rng), 0.4 * u(w.rng), 2.0 + 0.2 * u(w.rng));
        // 4 % depth errors along each keyframe's ray.
        o.points_in_a.push_back(world_from_a.Inverse() * x * (1.0 + 0.04 * n(w.rng)));
        o.points_in_b.push_back(world_from_b.Inverse() * x * (1.0 + 0.04 * n(w.rng)));
        o.sigma_a.push_back(0.04 * o.points_in_a.back().norm());
        o.sigma_b.push_back(0.04 * o.points_in_b.back().norm());
      }
      g.AddOverlap(o);
    }
    const auto t = g.MapTransform(1, 2, w.Lookup());
    EXPECT_TRUE(t.has_value());
    if (!t) return 1e9;
    const Sim3d truth = w.world_from_map[1].Inverse() * w.world_from_map[2];
    return common::RotationAngle((truth.Inverse() * *t).rotation) * 180.0 / M_PI;
  };
  double refined = 0, fitted = 0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    refined += rotation_error(true, seed) / 10;
    fitted += rotation_error(false, seed) / 10;
  }
  EXPECT_LT(refined, 0.7 * fitted) << "3D fit " << fitted << " deg, refined " << refined << " deg";
}

// A node's first keyframes have biased depth: the edge is decided on the overlaps between
// later keyframes and the transform fitted on those; young overlaps alone merge only past
// young_fallback_factor times the threshold.
TEST(FusionGraph, YoungKeyframesAreLeftOutOfTheDecisionAndTheTransform) {
  World w = MakeWorld(2);
  for (uint32_t k = 5; k < 8; ++k) {
    w.AddKeyframe({1, k});
    w.AddKeyframe({2, k});
  }
  FusionGraphOptions options;
  options.merge_threshold = 100;
  options.young_keyframes = 3;
  options.young_fallback_factor = 3.0;
  FusionGraph g(options);
  auto biased = [&](KeyframeId a, KeyframeId b) {  // b's depths 5 % too large
    KeyframeOverlap o = w.Overlap(a, b, 30, 60);
    for (Eigen::Vector3d& p : o.points_in_b) p *= 1.05;
    return o;
  };
  g.AddOverlap(biased({1, 0}, {2, 1}));
  g.AddOverlap(biased({1, 1}, {2, 0}));
  EXPECT_EQ(g.Weight(1, 2), 120);
  EXPECT_EQ(g.MatureWeight(1, 2), 0);
  EXPECT_FALSE(g.NextMerge(w.Lookup()).has_value());  // c = 120 > m, but only young pairs
  g.AddOverlap(w.Overlap({1, 5}, {2, 6}, 25, 60));
  EXPECT_FALSE(g.NextMerge(w.Lookup()).has_value());  // mature weight 60
  g.AddOverlap(w.Overlap({1, 6}, {2, 7}, 25, 60));
  auto d = g.NextMerge(w.Lookup());
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->weight, 120);
  EXPECT_EQ(d->overlaps.size(), 2u);  // the mature pairs only
  const Sim3d truth = w.world_from_map[1].Inverse() * w.world_from_map[2];
  EXPECT_TRUE(d->map_a_from_map_b.ToMatrix().isApprox(truth.ToMatrix(), 1e-6));

  // Only young overlaps: merged from them once the weight passes three times the threshold.
  World w2 = MakeWorld(2);
  FusionGraph g2(options);
  g2.AddOverlap(w2.Overlap({1, 0}, {2, 1}, 30, 250));
  EXPECT_FALSE(g2.NextMerge(w2.Lookup()).has_value());
  g2.AddOverlap(w2.Overlap({1, 1}, {2, 2}, 30, 60));
  auto d2 = g2.NextMerge(w2.Lookup());
  ASSERT_TRUE(d2.has_value());
  EXPECT_EQ(d2->overlaps.size(), 2u);
  const Sim3d truth2 = w2.world_from_map[1].Inverse() * w2.world_from_map[2];
  EXPECT_TRUE(d2->map_a_from_map_b.ToMatrix().isApprox(truth2.ToMatrix(), 1e-6));
}

TEST(FusionGraph, SameNodeOverlapsAreNotEdges) {
  World w = MakeWorld(1);
  FusionGraph g(Threshold(0));
  g.AddOverlap(w.Overlap({1, 0}, {1, 1}, 10, 50));
  EXPECT_TRUE(g.Edges().empty());
}

}  // namespace
}  // namespace dslam::mnode
