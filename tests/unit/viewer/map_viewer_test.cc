// The live viewer opens a real window (under Xvfb in CI: ctest runs this binary through
// xvfb-run when it is installed) and, fed node 1's map merged with node 2's, shows points in
// both nodes' colours. Skipped, with a message, without a display or without viz.
#include <gtest/gtest.h>

#include <cstdlib>

#include <opencv2/imgcodecs.hpp>

#include "enode/viewer/map_viewer.h"
#include "two_maps.h"

namespace dslam::enode {
namespace {

// Pixels whose hue is clearly blue (own map) / orange (first peer), whatever the shading.
void CountHues(const cv::Mat& bgr, int* blue, int* orange) {
  *blue = *orange = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      const int b = c[0], g = c[1], r = c[2];
      if (b > r + 60 && b > g + 20) ++*blue;
      if (r > b + 60 && g > b + 20 && r > g + 20) ++*orange;
    }
}

TEST(MapViewer, WindowShowsBothNodesColoursAfterAMerge) {
  if (!MapViewerAvailable()) GTEST_SKIP() << "built without OpenCV viz: no viewer to test";
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
    GTEST_SKIP() << "no X display: run under xvfb-run (ctest does when xvfb-run is installed)";
  MapViewer viewer;
  MapViewerOptions options;
  options.size = cv::Size(800, 600);
  ASSERT_TRUE(viewer.Start(options).ok());
  viewer.Publish(testing::TwoMaps(false));
  auto before = viewer.Screenshot();
  ASSERT_TRUE(before.ok()) << before.message();
  int blue = 0, orange = 0;
  CountHues(*before, &blue, &orange);
  EXPECT_GT(blue, 500);
  EXPECT_LT(orange, 50);

  viewer.Publish(testing::TwoMaps(true));
  auto after = viewer.Screenshot();
  ASSERT_TRUE(after.ok()) << after.message();
  ASSERT_GT(after->cols, 0);
  cv::imwrite(::testing::TempDir() + "/map_viewer_test.png", *after);
  CountHues(*after, &blue, &orange);
  EXPECT_GT(blue, 500);
  EXPECT_GT(orange, 500);
  viewer.Stop();
  EXPECT_TRUE(viewer.closed());
}

TEST(MapViewer, RefusesToStartWithoutADisplay) {
  if (!MapViewerAvailable()) GTEST_SKIP() << "built without OpenCV viz";
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display ? display : "";
  unsetenv("DISPLAY");
  MapViewer viewer;
  const common::Status s = viewer.Start({});
  if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("display"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace dslam::enode
