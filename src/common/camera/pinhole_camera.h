// Pinhole camera with radial-tangential (OpenCV "plumb bob") distortion.
// Pixel coordinates: (0,0) is the centre of the top-left pixel.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::common {

struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1 k2 p1 p2 k3, as in OpenCV.
  std::array<double, 5> distortion{0, 0, 0, 0, 0};

  bool HasDistortion() const;
  // Checks sizes, positive focal lengths, finite values, principal point in the image.
  Status Check() const;

  Eigen::Matrix3d K() const;
  cv::Mat CvK() const;
  cv::Mat CvDistortion() const;

  // Ideal (undistorted) projection and back-projection (z = 1).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const {
    return {fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy};
  }
  Eigen::Vector3d Unproject(const Eigen::Vector2d& px) const {
    return {(px.x() - cx) / fx, (px.y() - cy) / fy, 1.0};
  }
  // Applies the distortion model to normalised coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalised) const;
  // Projection through the distortion model.
  Eigen::Vector2d ProjectDistorted(const Eigen::Vector3d& p_cam) const;

  // The same camera at pyramid level `level` (each level halves the image).
  PinholeCamera Scaled(int level) const;
  // The undistorted camera used for SLAM (same K, no distortion).
  PinholeCamera Undistorted() const;

  std::string ToString() const;
};

// Maps that turn a distorted input image into the undistorted pinhole image of
// camera.Undistorted(): cv::remap(in, out, map_x, map_y, cv::INTER_LINEAR).
struct UndistortMaps {
  cv::Mat map_x, map_y;
  bool identity = true;
};
UndistortMaps MakeUndistortMaps(const PinholeCamera& camera);
cv::Mat Undistort(const cv::Mat& image, const UndistortMaps& maps);

}  // namespace dslam::common
