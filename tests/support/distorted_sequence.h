// A rendered TUM sequence seen through a lens with radial distortion its calibration file
// does not model: every image is resampled so that the point an ideal pinhole shows at
// normalised x appears at x (1 + k1 |x|^2), while camera.yaml stays the renderer's (no
// distortion). The copy lives beside the original and is made once, like RenderedSequence.
#pragma once

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/camera/calibration_io.h"
#include "common/camera/pinhole_camera.h"

namespace dslam::testing {

// The ideal image's pixel that a lens with radial term k1 shows at each pixel of `camera`.
inline void RadialDistortionMaps(const common::PinholeCamera& camera, double k1, cv::Mat* map_x,
                                 cv::Mat* map_y) {
  map_x->create(camera.height, camera.width, CV_32FC1);
  map_y->create(camera.height, camera.width, CV_32FC1);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const double xd = (u - camera.cx) / camera.fx, yd = (v - camera.cy) / camera.fy;
      double x = xd, y = yd;  // undistort: x (1 + k1 r^2) = xd by fixed-point iteration
      for (int i = 0; i < 20; ++i) {
        const double s = 1.0 + k1 * (x * x + y * y);
        x = xd / s;
        y = yd / s;
      }
      map_x->at<float>(v, u) = static_cast<float>(camera.fx * x + camera.cx);
      map_y->at<float>(v, u) = static_cast<float>(camera.fy * y + camera.cy);
    }
}

inline cv::Mat DistortRadially(const cv::Mat& image, const cv::Mat& map_x, const cv::Mat& map_y) {
  cv::Mat out;
  cv::remap(image, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

// The folder of `rendered` (a RenderedSequence) with its images distorted by `k1`.
inline std::string RadiallyDistortedSequence(const std::string& rendered, double k1) {
  namespace fs = std::filesystem;
  std::ostringstream name;
  name << fs::path(rendered).filename().string() << "-k1_" << k1;
  const fs::path dir = fs::path(rendered).parent_path() / name.str();
  if (fs::exists(dir / "groundtruth.txt")) return dir.string();
  auto camera = common::LoadCalibration(rendered + "/camera.yaml", 0, 0);
  EXPECT_TRUE(camera.ok()) << camera.message();
  if (!camera.ok()) return dir.string();
  cv::Mat map_x, map_y;
  RadialDistortionMaps(*camera, k1, &map_x, &map_y);
  const fs::path tmp = fs::path(rendered).parent_path() / (name.str() + ".tmp." + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp / "rgb");
  for (const char* f : {"camera.yaml", "rgb.txt"}) fs::copy_file(fs::path(rendered) / f, tmp / f);
  for (const fs::directory_entry& e : fs::directory_iterator(fs::path(rendered) / "rgb")) {
    const cv::Mat image = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
    EXPECT_FALSE(image.empty()) << e.path();
    cv::imwrite((tmp / "rgb" / e.path().filename()).string(), DistortRadially(image, map_x, map_y));
  }
  fs::copy_file(fs::path(rendered) / "groundtruth.txt", tmp / "groundtruth.txt");  // last: done
  fs::rename(tmp, dir, ec);
  if (ec) fs::remove_all(tmp, ec);
  return dir.string();
}

}  // namespace dslam::testing
