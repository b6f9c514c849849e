// Test helper: a textured plane z = depth (in world coordinates) seen by a pinhole camera;
// renders exact images and inverse depth maps for known poses. Fixed seed.
#pragma once

#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"

namespace dslam::enode::testing {

class TexturedPlane {
 public:
  // Plane n . X = offset in world coordinates; texture covers [-extent, extent]^2 in (x, y).
  TexturedPlane(Eigen::Vector3d normal, double offset, double extent = 4.0, int seed = 7)
      : n_(normal.normalized()), offset_(offset), extent_(extent) {
    cv::RNG rng(seed);
    cv::Mat noise(1024, 1024, CV_32FC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::Mat fine, coarse;
    cv::GaussianBlur(noise, fine, cv::Size(0, 0), 2.0);
    cv::GaussianBlur(noise, coarse, cv::Size(0, 0), 8.0);
    texture_ = 0.5 * fine + 0.5 * coarse;
    cv::normalize(texture_, texture_, 10, 245, cv::NORM_MINMAX);
  }

  static common::PinholeCamera Camera(int w = 320, int h = 240) {
    common::PinholeCamera c;
    c.width = w;
    c.height = h;
    c.fx = c.fy = 0.8 * w;
    c.cx = (w - 1) / 2.0;
    c.cy = (h - 1) / 2.0;
    return c;
  }

  // Grey image seen from world_from_cam.
  cv::Mat Render(const common::PinholeCamera& cam, const common::Rigid3d& world_from_cam) const {
    cv::Mat img(cam.height, cam.width, CV_8UC1);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        Eigen::Vector3d X;
        double v = 0.0;
        if (Intersect(cam, world_from_cam, x, y, &X)) v = Texture(X.x(), X.y());
        img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(v);
      }
    return img;
  }

  // Inverse depth (1 / z in the camera) of every pixel.
  std::vector<float> InvDepth(const common::PinholeCamera& cam,
                              const common::Rigid3d& world_from_cam) const {
    std::vector<float> d(static_cast<size_t>(cam.width) * cam.height, 0.f);
    const common::Rigid3d cam_from_world = world_from_cam.Inverse();
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        Eigen::Vector3d X;
        if (Intersect(cam, world_from_cam, x, y, &X))
          d[static_cast<size_t>(y) * cam.width + x] = static_cast<float>(1.0 / (cam_from_world * X).z());
      }
    return d;
  }

 private:
  bool Intersect(const common::PinholeCamera& cam, const common::Rigid3d& world_from_cam, int x,
                 int y, Eigen::Vector3d* X) const {
    const Eigen::Vector3d dir = world_from_cam.rotation * cam.Unproject({x, y});
    const Eigen::Vector3d o = world_from_cam.translation;
    const double denom = n_.dot(dir);
    if (std::abs(denom) < 1e-9) return false;
    const double s = (offset_ - n_.dot(o)) / denom;
    if (s <= 0) return false;
    *X = o + s * dir;
    return true;
  }
  double Texture(double wx, double wy) const {
    const double u = (wx / extent_ * 0.5 + 0.5) * (texture_.cols - 1);
    const double v = (wy / extent_ * 0.5 + 0.5) * (texture_.rows - 1);
    if (u < 0 || v < 0 || u >= texture_.cols - 1 || v >= texture_.rows - 1) return 128.0;
    const int iu = static_cast<int>(u), iv = static_cast<int>(v);
    const double du = u - iu, dv = v - iv;
    return (1 - dv) * ((1 - du) * texture_.at<float>(iv, iu) + du * texture_.at<float>(iv, iu + 1)) +
           dv * ((1 - du) * texture_.at<float>(iv + 1, iu) + du * texture_.at<float>(iv + 1, iu + 1));
  }

  Eigen::Vector3d n_;
  double offset_;
  double extent_;
  cv::Mat texture_;
};

}  // namespace dslam::enode::testing
