// Tracking time per 640x480 frame: direct alignment of a rendered textured-plane frame
// against a semi-dense keyframe (all pyramid levels, the enode's default options).
#include <benchmark/benchmark.h>

#include "enode/tracking/direct_tracker.h"
#include "../../unit/enode/textured_plane.h"

namespace dslam::enode {
namespace {

// The textured plane seen from the origin as a semi-dense keyframe (gradient >= 6 grey/px),
// and a frame rendered at exp(xi).
struct PlaneScene {
  common::PinholeCamera cam = testing::TexturedPlane::Camera(640, 480);
  testing::TexturedPlane plane{Eigen::Vector3d(0.1, -0.2, 1.0), 2.0};
  TrackingReferencePtr ref;
  explicit PlaneScene(int max_points) {
    const common::ImagePyramid kf(plane.Render(cam, common::Rigid3d()), 5);
    std::vector<float> d = plane.InvDepth(cam, common::Rigid3d());
    std::vector<float> v(d.size(), 1e-4f);
    for (size_t i = 0; i < d.size(); ++i)
      if (kf.level(0).gradient_sq[i] < 36.f) d[i] = v[i] = 0.f;
    ref = BuildTrackingReference({0, 0}, common::Sim3d(), cam, kf, d, v, max_points);
  }
  common::ImagePyramid Frame(const Eigen::Matrix<double, 6, 1>& xi) const {
    return common::ImagePyramid(plane.Render(cam, common::Rigid3d::Exp(xi)), 5);
  }
};

void BM_TrackFrame640x480(benchmark::State& state) {
  const PlaneScene scene(static_cast<int>(state.range(0)));
  const TrackingReferencePtr& ref = scene.ref;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.02, -0.01, 0.03, 0.005, -0.004, 0.002;
  const common::ImagePyramid frame = scene.Frame(xi);
  DirectTracker tracker(TrackerOptions{});
  for (auto _ : state) {
    TrackResult r = tracker.Track(*ref, frame, common::Rigid3d(), 1.f, 0.f);
    benchmark::DoNotOptimize(r);
  }
  state.counters["evals"] = tracker.Track(*ref, frame, common::Rigid3d(), 1.f, 0.f).point_evaluations;
  state.counters["points_l0"] = static_cast<double>(ref->levels[0].size());
}
BENCHMARK(BM_TrackFrame640x480)->Arg(12000)->Arg(6000)->Arg(0)->Unit(benchmark::kMillisecond);

// A frame the first alignment does not reach (a 6 deg pan the guess did not foresee): the
// cost of the motion hypotheses, paid only on such frames.
void BM_TrackFastTurn640x480(benchmark::State& state) {
  const PlaneScene scene(6000);
  const TrackingReferencePtr& ref = scene.ref;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.02, 0.0, 0.03, 0.03, 0.10, 0.0;
  const common::ImagePyramid frame = scene.Frame(xi);
  DirectTracker tracker(TrackerOptions{});
  TrackResult last;
  for (auto _ : state) {
    last = tracker.Track(*ref, frame, common::Rigid3d(), 1.f, 0.f, {}, 0.9f);
    benchmark::DoNotOptimize(last);
  }
  state.counters["hypotheses"] = last.attempts;
  state.counters["lost"] = last.lost;
}
BENCHMARK(BM_TrackFastTurn640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dslam::enode

BENCHMARK_MAIN();
