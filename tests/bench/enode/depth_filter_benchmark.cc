// Depth filter time per 640x480 frame, on one thread: a stereo observation of a rendered
// textured plane (every candidate pixel searched along its epipolar line), from no depth
// (the long searches that create hypotheses) and from converged depth (the short searches
// that update them), and the regularisation that follows every observation.
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include "enode/mapping/depth_map.h"
#include "../../unit/enode/textured_plane.h"

namespace dslam::enode {
namespace {

struct StereoScene {
  common::PinholeCamera cam = testing::TexturedPlane::Camera(640, 480);
  testing::TexturedPlane plane{Eigen::Vector3d(0.1, -0.2, 1.0), 2.0};
  std::shared_ptr<const common::ImagePyramid> keyframe;
  common::ImagePyramid frame;
  common::Rigid3d frame_from_kf;
  StereoScene()
      : keyframe(std::make_shared<common::ImagePyramid>(plane.Render(cam, common::Rigid3d()), 5)),
        frame(plane.Render(cam, Pose()), 5), frame_from_kf(Pose().Inverse()) {}
  static common::Rigid3d Pose() {
    Eigen::Matrix<double, 6, 1> xi;
    xi << 0.03, 0.01, 0.0, 0.002, -0.003, 0.001;  // world_from_frame: 3 cm sideways
    return common::Rigid3d::Exp(xi);
  }
  // The filter with the plane's true depth at every candidate pixel (converged).
  std::unique_ptr<DepthMap> Converged() const {
    auto depth = std::make_unique<DepthMap>(cam, keyframe, DepthMapOptions{});
    const std::vector<float> d = plane.InvDepth(cam, common::Rigid3d());
    for (int y = 3; y < cam.height - 3; ++y)
      for (int x = 3; x < cam.width - 3; ++x) {
        const float id = d[static_cast<size_t>(y) * cam.width + x];
        if (id > 0.f && keyframe->level(0).gradient_sq[static_cast<size_t>(y) * cam.width + x] >= 36.f)
          depth->SetHypothesis(x, y, id, 1e-4f * id * id, 10);
      }
    return depth;
  }
};

void BM_ObserveCreate640x480(benchmark::State& state) {
  cv::setNumThreads(1);
  const StereoScene scene;
  ObserveStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    DepthMap depth(scene.cam, scene.keyframe, DepthMapOptions{});
    state.ResumeTiming();
    stats = depth.Observe(scene.frame, scene.frame_from_kf, 1.f, 0.f, /*create=*/true);
    benchmark::DoNotOptimize(stats);
  }
  state.counters["created"] = stats.created;
  state.counters["failed"] = stats.failed;
  cv::setNumThreads(-1);
}
BENCHMARK(BM_ObserveCreate640x480)->Unit(benchmark::kMillisecond);

void BM_ObserveUpdate640x480(benchmark::State& state) {
  cv::setNumThreads(1);
  const StereoScene scene;
  ObserveStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    std::unique_ptr<DepthMap> depth = scene.Converged();
    state.ResumeTiming();
    stats = depth->Observe(scene.frame, scene.frame_from_kf, 1.f, 0.f, /*create=*/false);
    benchmark::DoNotOptimize(stats);
  }
  state.counters["updated"] = stats.updated;
  state.counters["failed"] = stats.failed;
  cv::setNumThreads(-1);
}
BENCHMARK(BM_ObserveUpdate640x480)->Unit(benchmark::kMillisecond);

void BM_Regularise640x480(benchmark::State& state) {
  cv::setNumThreads(1);
  const StereoScene scene;
  int valid = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::unique_ptr<DepthMap> depth = scene.Converged();
    state.ResumeTiming();
    depth->Regularise();
    state.PauseTiming();
    valid = depth->NumValid();
    state.ResumeTiming();
  }
  state.counters["valid"] = valid;
  cv::setNumThreads(-1);
}
BENCHMARK(BM_Regularise640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dslam::enode

BENCHMARK_MAIN();
