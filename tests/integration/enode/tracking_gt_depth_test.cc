// Direct alignment on a rendered sequence (dslam-render --depth) with ground-truth keyframe
// depth: isolates tracking accuracy from mapping. Skipped when the data set is absent
// (DSLAM_RENDERED_DEPTH_SEQUENCE points at it).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "common/camera/calibration_io.h"
#include "common/io/trajectory_io.h"
#include "enode/mapping/depth_map.h"
#include "enode/tracking/direct_tracker.h"

namespace dslam::enode {
namespace {

TEST(TrackingGtDepthTest, TracksRenderedFramesAgainstFirst) {
  const char* dir_env = std::getenv("DSLAM_RENDERED_DEPTH_SEQUENCE");
  if (!dir_env) GTEST_SKIP() << "set DSLAM_RENDERED_DEPTH_SEQUENCE to a dslam-render --depth output";
  const std::string dir = dir_env;
  auto cam = common::LoadCalibration(dir + "/camera.yaml");
  ASSERT_TRUE(cam.ok()) << cam.message();
  auto gt = common::ReadTumTrajectory(dir + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok());
  auto image = [&](int i) {
    char b[64];
    std::snprintf(b, sizeof(b), "/rgb/%06d.png", i);
    return cv::imread(dir + b, cv::IMREAD_GRAYSCALE);
  };
  char b[64];
  std::snprintf(b, sizeof(b), "/depth/%06d.png", 0);
  const cv::Mat depth = cv::imread(dir + b, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(depth.empty());
  const common::ImagePyramid kf(image(0), 5);
  std::vector<float> d(static_cast<size_t>(cam->width) * cam->height, 0.f), v(d.size(), 0.f);
  for (int y = 0; y < cam->height; ++y)
    for (int x = 0; x < cam->width; ++x) {
      const size_t i = static_cast<size_t>(y) * cam->width + x;
      const float z = depth.at<uint16_t>(y, x) / 5000.f;
      if (z <= 0.f || kf.level(0).gradient_sq[i] < 36.f) continue;
      d[i] = 1.f / z;
      v[i] = 1e-4f * d[i] * d[i];
    }
  const TrackingReferencePtr ref =
      BuildTrackingReference({0, 0}, common::Sim3d(), *cam, kf, d, v, 8000);
  DirectTracker tracker(TrackerOptions{});
  common::Rigid3d last, prev;
  double worst = 0.0;
  const int n = std::min<int>(60, static_cast<int>(gt->size()));
  for (int i = 1; i < n; ++i) {
    const common::ImagePyramid frame(image(i), 5);
    const common::Rigid3d guess = last * prev.Inverse() * last;
    const TrackResult r = tracker.Track(*ref, frame, guess, 1.f, 0.f);
    prev = last;
    last = r.frame_from_kf;
    const common::Rigid3d truth = (*gt)[i].world_from_cam.Inverse() * (*gt)[0].world_from_cam;
    const double err = (r.frame_from_kf.translation - truth.translation).norm();
    worst = std::max(worst, err);
    std::cerr << i << " err_mm " << err * 1000 << " |t| " << truth.translation.norm() * 1000
              << " good " << r.good_fraction << "\n";
  }
  EXPECT_LT(worst, 0.002);
}

TEST(TrackingGtDepthTest, DepthFilterWithGroundTruthPoses) {
  const char* dir_env = std::getenv("DSLAM_RENDERED_DEPTH_SEQUENCE");
  if (!dir_env) GTEST_SKIP() << "set DSLAM_RENDERED_DEPTH_SEQUENCE to a dslam-render --depth output";
  const std::string dir = dir_env;
  auto cam = common::LoadCalibration(dir + "/camera.yaml");
  ASSERT_TRUE(cam.ok()) << cam.message();
  auto gt = common::ReadTumTrajectory(dir + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok());
  auto image = [&](int i) {
    char b[64];
    std::snprintf(b, sizeof(b), "/rgb/%06d.png", i);
    return cv::imread(dir + b, cv::IMREAD_GRAYSCALE);
  };
  const cv::Mat depth = cv::imread(dir + "/depth/000000.png", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(depth.empty());
  auto kf = std::make_shared<common::ImagePyramid>(image(0), 5);
  DepthMap map(*cam, kf, DepthMapOptions{});
  const int n = std::min<int>(20, static_cast<int>(gt->size()));
  for (int i = 1; i < n; ++i) {
    const common::ImagePyramid frame(image(i), 5);
    const common::Rigid3d frame_from_kf = (*gt)[i].world_from_cam.Inverse() * (*gt)[0].world_from_cam;
    map.Observe(frame, frame_from_kf, 1.f, 0.f, true);
    map.Regularise();
    std::vector<double> errs;
    for (int y = 0; y < map.height(); ++y)
      for (int x = 0; x < map.width(); ++x) {
        const DepthPixel& p = map.at(x, y);
        const float z = depth.at<uint16_t>(y, x) / 5000.f;
        if (!p.valid || z <= 0.f) continue;
        errs.push_back(std::abs(p.inv_depth * z - 1.0));
      }
    std::sort(errs.begin(), errs.end());
    if (errs.empty()) continue;
    std::cerr << i << " n " << errs.size() << " median_rel " << errs[errs.size() / 2] << " p90 "
              << errs[errs.size() * 9 / 10] << "\n";
    if (i == n - 1) {
      EXPECT_LT(errs[errs.size() / 2], 0.01);
    }
  }
}

}  // namespace
}  // namespace dslam::enode
