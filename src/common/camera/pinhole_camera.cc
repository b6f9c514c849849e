#include "common/camera/pinhole_camera.h"

#include <cmath>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::common {

bool PinholeCamera::HasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

Status PinholeCamera::Check() const {
  if (width <= 0 || height <= 0)
    return Status::Error("camera: image size " + std::to_string(width) + "x" +
                         std::to_string(height) + " is not positive");
  for (double v : {fx, fy, cx, cy})
    if (!std::isfinite(v)) return Status::Error("camera: intrinsics are not finite");
  for (double v : distortion)
    if (!std::isfinite(v)) return Status::Error("camera: distortion is not finite");
  if (fx <= 0 || fy <= 0) return Status::Error("camera: focal lengths must be positive");
  if (cx < 0 || cx > width || cy < 0 || cy > height)
    return Status::Error("camera: principal point (" + std::to_string(cx) + ", " +
                         std::to_string(cy) + ") lies outside the " + std::to_string(width) +
                         "x" + std::to_string(height) + " image");
  return Status::Ok();
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

cv::Mat PinholeCamera::CvK() const {
  return (cv::Mat_<double>(3, 3) << fx, 0, cx, 0, fy, cy, 0, 0, 1);
}

cv::Mat PinholeCamera::CvDistortion() const {
  return (cv::Mat_<double>(1, 5) << distortion[0], distortion[1], distortion[2], distortion[3],
          distortion[4]);
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& n) const {
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d PinholeCamera::ProjectDistorted(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = Distort({p.x() / p.z(), p.y() / p.z()});
  return {fx * d.x() + cx, fy * d.y() + cy};
}

PinholeCamera PinholeCamera::Scaled(int level) const {
  PinholeCamera c = *this;
  const double f = 1.0 / static_cast<double>(1 << level);
  c.width = width >> level;
  c.height = height >> level;
  c.fx = fx * f;
  c.fy = fy * f;
  // Pixel centres: a level-l pixel covers 2^l level-0 pixels.
  c.cx = (cx + 0.5) * f - 0.5;
  c.cy = (cy + 0.5) * f - 0.5;
  return c;
}

PinholeCamera PinholeCamera::Undistorted() const {
  PinholeCamera c = *this;
  c.distortion = {0, 0, 0, 0, 0};
  return c;
}

std::string PinholeCamera::ToString() const {
  std::ostringstream out;
  out << width << "x" << height << " fx=" << fx << " fy=" << fy << " cx=" << cx << " cy=" << cy;
  if (HasDistortion())
    out << " dist=[" << distortion[0] << " " << distortion[1] << " " << distortion[2] << " "
        << distortion[3] << " " << distortion[4] << "]";
  return out.str();
}

UndistortMaps MakeUndistortMaps(const PinholeCamera& camera) {
  UndistortMaps maps;
  if (!camera.HasDistortion()) return maps;
  maps.identity = false;
  cv::initUndistortRectifyMap(camera.CvK(), camera.CvDistortion(), cv::Mat(), camera.CvK(),
                              cv::Size(camera.width, camera.height), CV_32FC1, maps.map_x,
                              maps.map_y);
  return maps;
}

cv::Mat Undistort(const cv::Mat& image, const UndistortMaps& maps) {
  if (maps.identity) return image;
  cv::Mat out;
  cv::remap(image, out, maps.map_x, maps.map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace dslam::common
