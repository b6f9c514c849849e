// Cost of refining a merge's map transform on the rays (common::RefineSim3OnRays), as the
// mnode runs it on every merge decision and refit: N point pairs from 8 keyframe pairs, 3 %
// depth errors, starting 1 deg / 2 % off.
//   ray_sim3_bench
#include <benchmark/benchmark.h>

#include <random>

#include "common/geometry/ray_sim3.h"

namespace dslam::common {
namespace {

std::vector<RayPointPair> MakePairs(int n, Sim3d* truth) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random_sim3 = [&](double spread) {
    Vector7d v;
    for (int i = 0; i < 7; ++i) v(i) = spread * g(rng);
    return Sim3d::Exp(v);
  };
  const Sim3d world_from_map_a = random_sim3(1.0), world_from_map_b = random_sim3(1.0);
  *truth = world_from_map_a.Inverse() * world_from_map_b;
  std::vector<RayPointPair> pairs;
  for (int i = 0; i < n; ++i) {
    const int k = i % 8;
    const Sim3d world_from_a(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * k, 0, 0), 1.0);
    const Sim3d world_from_b(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                             Eigen::Vector3d(0.1 * k - 0.4, 0, 0.1), 1.0);
    const Eigen::Vector3d x(u(rng), 0.6 * u(rng), 2.0 + 0.3 * u(rng));
    RayPointPair p;
    p.map_a_from_kf_a = world_from_map_a.Inverse() * world_from_a;
    p.map_b_from_kf_b = world_from_map_b.Inverse() * world_from_b;
    p.in_kf_a = world_from_a.Inverse() * x * (1.0 + 0.03 * g(rng));
    p.in_kf_b = world_from_b.Inverse() * x * (1.0 + 0.03 * g(rng));
    p.sigma_a = 0.03 * p.in_kf_a.norm();
    p.sigma_b = 0.03 * p.in_kf_b.norm();
    pairs.push_back(p);
  }
  return pairs;
}

void BM_RefineSim3OnRays(benchmark::State& state) {
  Sim3d truth;
  const std::vector<RayPointPair> pairs = MakePairs(static_cast<int>(state.range(0)), &truth);
  Vector7d off;
  off << 0.01, -0.01, 0.02, 0.017, 0.0, 0.0, 0.02;
  const Sim3d start = Sim3d::Exp(off) * truth;
  for (auto _ : state) {
    auto refined = RefineSim3OnRays(pairs, start);
    benchmark::DoNotOptimize(refined);
  }
  state.counters["points"] = static_cast<double>(pairs.size());
}
BENCHMARK(BM_RefineSim3OnRays)->Arg(100)->Arg(1000)->Arg(5000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dslam::common

BENCHMARK_MAIN();
