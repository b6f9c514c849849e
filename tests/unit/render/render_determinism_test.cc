// Same seed -> identical scene and images; a different seed -> a different scene.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"
#include "render/sensor.h"

namespace dslam::tools {
namespace {

cv::Mat RenderGrey(uint32_t seed, uint32_t frame_seed) {
  SceneOptions options;
  options.seed = seed;
  const Scene scene = BuildScene(options).value();
  const common::PinholeCamera camera = DefaultCamera(320, 240);
  Rasteriser rasteriser(&scene, camera);
  const RenderedFrame frame =
      rasteriser.Render(WorldFromCam(FindSequence("S01-B-0").value(), 2.0));
  return ApplySensor(frame.intensity, 2.0, frame_seed, SensorOptions());
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1) / a.total(); }

TEST(RenderDeterminismTest, SameSeedGivesIdenticalImages) {
  const cv::Mat a = RenderGrey(7, 3);
  const cv::Mat b = RenderGrey(7, 3);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

TEST(RenderDeterminismTest, OtherSeedGivesOtherScene) {
  const cv::Mat a = RenderGrey(7, 3);
  const cv::Mat b = RenderGrey(8, 3);
  EXPECT_GT(MeanAbsDiff(a, b), 10.0);
  SceneOptions o7, o8;
  o7.seed = 7;
  o8.seed = 8;
  const Scene s7 = BuildScene(o7).value(), s8 = BuildScene(o8).value();
  ASSERT_FALSE(s7.boxes.empty());
  EXPECT_NE(s7.boxes[0].centre_xy, s8.boxes[0].centre_xy);
  EXPECT_GE(s7.boxes.size(), 24u);  // a few dozen boxes
}

TEST(RenderDeterminismTest, NoiseDependsOnFrameSeedOnly) {
  const cv::Mat a = RenderGrey(7, 3);
  const cv::Mat b = RenderGrey(7, 4);
  const double diff = MeanAbsDiff(a, b);
  EXPECT_GT(diff, 0.3);  // sigma 1 noise differs
  EXPECT_LT(diff, 2.5);  // but the scene is the same
}

}  // namespace
}  // namespace dslam::tools
