// The local window's photometric bundle adjustment (photometric_window.h): one solve over
// N keyframes of a rendered 640x480 textured plane, poses perturbed by 1 cm / 0.25 deg and
// inverse depths by 5 %, the oldest keyframe fixed. Reports time per solve and per
// iteration, points and residual blocks.
#include <benchmark/benchmark.h>

#include "../../unit/enode/window_scene.h"

namespace dslam::enode {
namespace {

void BM_WindowSolve640x480(benchmark::State& state) {
  WindowOptions opt;
  opt.points_per_keyframe = static_cast<int>(state.range(1));
  const testing::Scene scene =
      testing::MakeScene(static_cast<int>(state.range(0)), 1, 0.05, -1, 640, opt);
  WindowSummary last;
  double iterations = 0.0, solves = 0.0, solve_ms = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    testing::Scene s = scene;
    std::mt19937 rng(3);
    for (size_t k = 1; k < s.kfs.size(); ++k)
      s.kfs[k].world_from_kf = testing::Perturb(s.truth[k], 0.01, 0.004, &rng);
    state.ResumeTiming();
    last = OptimiseWindow(s.camera, &s.kfs, opt);
    iterations += last.iterations;
    solves += 1.0;
    solve_ms += last.solve_ms;
  }
  state.counters["points"] = last.points;
  state.counters["residual_blocks"] = last.residual_blocks;
  state.counters["iterations"] = iterations / std::max(1.0, solves);
  // Wall time inside the solve per Levenberg-Marquardt iteration (the system built, solved
  // and the step evaluated, rejected steps included).
  state.counters["ms_per_iteration"] = solve_ms / std::max(1.0, iterations);
}
BENCHMARK(BM_WindowSolve640x480)
    ->Args({4, 300})
    ->Args({6, 300})
    ->Args({8, 300})
    ->Args({6, 600})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dslam::enode

BENCHMARK_MAIN();
