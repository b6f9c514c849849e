#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "common/camera/calibration_io.h"
#include "common/camera/pinhole_camera.h"
#include "support/test_data.h"

namespace dslam::common {
namespace {

const std::string kData = testing::SharedDataDir();

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dslam_camera_" + name)).string();
}

PinholeCamera Example() {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = 520.5;
  c.fy = 519.25;
  c.cx = 320.1;
  c.cy = 240.7;
  c.distortion = {-0.2, 0.05, 0.001, -0.0005, 0.01};
  return c;
}

TEST(PinholeCamera, ProjectUnprojectRoundTrip) {
  const PinholeCamera c = Example();
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const Eigen::Vector2d px = c.Project(p);
  EXPECT_TRUE((c.Unproject(px) * p.z()).isApprox(p, 1e-12));
}

TEST(PinholeCamera, DistortionMatchesOpenCv) {
  const PinholeCamera c = Example();
  std::vector<cv::Point3d> pts = {{0.3, -0.2, 2.0}, {-0.5, 0.4, 1.5}, {0.0, 0.0, 1.0}};
  std::vector<cv::Point2d> out;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c.CvK(), c.CvDistortion(), out);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d px = c.ProjectDistorted({pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(px.x(), out[i].x, 1e-9);
    EXPECT_NEAR(px.y(), out[i].y, 1e-9);
  }
}

TEST(PinholeCamera, PyramidLevelsKeepPixelCentres) {
  const PinholeCamera c = Example();
  const PinholeCamera l1 = c.Scaled(1);
  EXPECT_EQ(l1.width, 320);
  const Eigen::Vector3d p(0.1, 0.2, 1.0);
  const Eigen::Vector2d a = c.Project(p), b = l1.Project(p);
  EXPECT_NEAR((a.x() + 0.5) / 2 - 0.5, b.x(), 1e-12);
  EXPECT_NEAR((a.y() + 0.5) / 2 - 0.5, b.y(), 1e-12);
}

TEST(PinholeCamera, CheckRejectsBadIntrinsics) {
  PinholeCamera c = Example();
  EXPECT_TRUE(c.Check().ok());
  c.fx = -1;
  EXPECT_FALSE(c.Check().ok());
  c = Example();
  c.cx = 5000;
  EXPECT_FALSE(c.Check().ok());
  c = Example();
  c.width = 0;
  EXPECT_FALSE(c.Check().ok());
}

TEST(CalibrationIo, OpenCvYamlRoundTrip) {
  const PinholeCamera c = Example();
  const std::string path = TempPath("roundtrip.yaml");
  ASSERT_TRUE(WriteOpenCvYaml(c, path).ok());
  auto back = LoadCalibration(path);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->width, c.width);
  EXPECT_DOUBLE_EQ(back->fx, c.fx);
  EXPECT_DOUBLE_EQ(back->cy, c.cy);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(back->distortion[i], c.distortion[i]);
}

TEST(CalibrationIo, ReadsKittiAndEuroc) {
  DSLAM_REQUIRE_SHARED_DATA("kitti07_0-99");
  DSLAM_REQUIRE_SHARED_DATA("euroc_v101_micro");
  auto kitti = LoadCalibration(kData + "/kitti07_0-99/calib.txt", 1226, 370);
  ASSERT_TRUE(kitti.ok()) << kitti.message();
  EXPECT_NEAR(kitti->fx, 707.0912, 1e-6);
  EXPECT_NEAR(kitti->cx, 601.8873, 1e-6);
  EXPECT_NEAR(kitti->cy, 183.1104, 1e-6);
  EXPECT_FALSE(kitti->HasDistortion());
  EXPECT_FALSE(LoadCalibration(kData + "/kitti07_0-99/calib.txt").ok());  // needs the size

  auto euroc = LoadCalibration(kData + "/euroc_v101_micro/mav0/cam0/sensor.yaml");
  ASSERT_TRUE(euroc.ok()) << euroc.message();
  EXPECT_EQ(euroc->width, 752);
  EXPECT_NEAR(euroc->fy, 457.296, 1e-9);
  EXPECT_NEAR(euroc->distortion[0], -0.28340811, 1e-12);
}

TEST(CalibrationIo, ClearErrorsOnBadFiles) {
  EXPECT_FALSE(LoadCalibration("/nonexistent/calib.yaml").ok());
  const std::string path = TempPath("bad.yaml");
  {
    std::ofstream out(path);
    out << "%YAML:1.0\nimage_width: 640\nimage_height: 480\ncamera_matrix: [1, 2]\n";
  }
  auto r = LoadCalibration(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("camera_matrix"), std::string::npos) << r.message();
}

TEST(Undistort, MapsRemoveDistortion) {
  PinholeCamera c = Example();
  const UndistortMaps maps = MakeUndistortMaps(c);
  ASSERT_FALSE(maps.identity);
  // A point projected through the distortion model is found back at its ideal pixel.
  const Eigen::Vector3d p(0.4, -0.3, 2.0);
  const Eigen::Vector2d ideal = c.Project(p), distorted = c.ProjectDistorted(p);
  const int u = static_cast<int>(std::round(ideal.x())), v = static_cast<int>(std::round(ideal.y()));
  const Eigen::Vector2d ideal_at = c.ProjectDistorted(c.Unproject(Eigen::Vector2d(u, v)));
  EXPECT_NEAR(maps.map_x.at<float>(v, u), ideal_at.x(), 1e-2);
  EXPECT_NEAR(maps.map_y.at<float>(v, u), ideal_at.y(), 1e-2);
  EXPECT_LT((distorted - ideal_at).norm(), 3.0);
  EXPECT_TRUE(MakeUndistortMaps(c.Undistorted()).identity);
}

}  // namespace
}  // namespace dslam::common
