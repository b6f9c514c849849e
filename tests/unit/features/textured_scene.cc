#include "textured_scene.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace dslam::test {

common::PinholeCamera TestCamera() {
  common::PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

cv::Mat MakeTexture(int width, int height, uint32_t seed) {
  cv::RNG rng(seed);
  cv::Mat acc = cv::Mat::zeros(height, width, CV_32F);
  for (int scale : {4, 8, 16, 32}) {
    cv::Mat small(std::max(2, height / scale), std::max(2, width / scale), CV_32F);
    rng.fill(small, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::Mat big;
    cv::resize(small, big, acc.size(), 0, 0, cv::INTER_CUBIC);
    acc += big * (scale / 8.0);
  }
  cv::Mat out;
  cv::normalize(acc, out, 0, 255, cv::NORM_MINMAX, CV_8U);
  for (int i = 0; i < width * height / 4000; ++i) {
    const cv::Point c(rng.uniform(0, width), rng.uniform(0, height));
    const int grey = rng.uniform(0, 256);
    if (rng.uniform(0, 2) == 0) {
      cv::circle(out, c, rng.uniform(3, 15), cv::Scalar(grey), cv::FILLED, cv::LINE_AA);
    } else {
      const cv::Point d(rng.uniform(4, 24), rng.uniform(4, 24));
      cv::rectangle(out, c, c + d, cv::Scalar(grey), cv::FILLED);
    }
  }
  return out;
}

TexturedPlane MakePlane(uint32_t seed, int size_px, double texel_m) {
  return {MakeTexture(size_px, size_px, seed), texel_m};
}

double PlaneInvDepth(const common::PinholeCamera& camera, const common::Rigid3d& cam_from_world,
                     const Eigen::Vector2d& px) {
  const Eigen::Vector3d n_c = cam_from_world.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d ray = camera.Unproject(px);
  const double inv_depth = n_c.dot(ray) / n_c.dot(cam_from_world.translation);
  return inv_depth > 0.0 ? inv_depth : 0.0;
}

RenderedView RenderPlane(const TexturedPlane& plane, const common::PinholeCamera& camera,
                         const common::Rigid3d& cam_from_world, float min_gradient,
                         float variance_per_inv_depth) {
  const double s = plane.texel_m;
  const double half_w = 0.5 * (plane.texture.cols - 1), half_h = 0.5 * (plane.texture.rows - 1);
  Eigen::Matrix3d world_from_tex;
  world_from_tex << s, 0, -s * half_w, 0, s, -s * half_h, 0, 0, 1;
  const Eigen::Matrix3d r = cam_from_world.rotation.toRotationMatrix();
  Eigen::Matrix3d cam_from_plane;
  cam_from_plane << r.col(0), r.col(1), cam_from_world.translation;
  const Eigen::Matrix3d h = camera.K() * cam_from_plane * world_from_tex;
  cv::Mat h_cv(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h_cv.at<double>(i, j) = h(i, j);

  RenderedView view;
  const cv::Size size(camera.width, camera.height);
  cv::warpPerspective(plane.texture, view.image, h_cv, size, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat inside;
  cv::warpPerspective(cv::Mat(plane.texture.size(), CV_8U, cv::Scalar(255)), inside, h_cv, size,
                      cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::erode(inside, inside, cv::Mat(), cv::Point(-1, -1), 2);

  cv::Mat gx, gy;
  cv::Sobel(view.image, gx, CV_32F, 1, 0, 3, 0.25);
  cv::Sobel(view.image, gy, CV_32F, 0, 1, 3, 0.25);
  view.inv_depth = cv::Mat::zeros(size, CV_32F);
  view.variance = cv::Mat::zeros(size, CV_32F);
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      if (!inside.at<uint8_t>(v, u)) continue;
      const float g = std::hypot(gx.at<float>(v, u), gy.at<float>(v, u));
      if (g < min_gradient) continue;
      const double d = PlaneInvDepth(camera, cam_from_world, Eigen::Vector2d(u, v));
      if (d <= 0.0) continue;
      view.inv_depth.at<float>(v, u) = static_cast<float>(d);
      view.variance.at<float>(v, u) = static_cast<float>(variance_per_inv_depth * d);
    }
  }
  return view;
}

common::Rigid3d LookAtPlane(double x, double y, double height, double yaw_rad, double tilt_rad) {
  // world_from_cam: camera centre at (x, y, -height), optical axis +z (towards the plane).
  const Eigen::Quaterniond r = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ())) *
                               Eigen::Quaterniond(Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()));
  const common::Rigid3d world_from_cam(r, Eigen::Vector3d(x, y, -height));
  return world_from_cam.Inverse();
}

common::Keyframe MakeKeyframe(common::KeyframeId id, const TexturedPlane& plane,
                              const common::PinholeCamera& camera,
                              const common::Rigid3d& cam_from_world, double depth_scale) {
  RenderedView view = RenderPlane(plane, camera, cam_from_world);
  common::Keyframe kf;
  kf.id = id;
  kf.camera = camera;
  kf.image = view.image;
  kf.inv_depth = view.inv_depth * depth_scale;
  kf.variance = view.variance * (depth_scale * depth_scale);
  // Keyframe points are camera points / depth_scale, so map_from_kf carries scale depth_scale.
  const common::Rigid3d world_from_cam = cam_from_world.Inverse();
  kf.map_from_kf = common::Sim3d(world_from_cam.rotation, world_from_cam.translation,
                                 depth_scale);
  return kf;
}

cv::Mat RandomSiftDescriptors(int n, std::mt19937* rng) {
  std::gamma_distribution<float> g(0.6f, 1.f);
  cv::Mat d(n, 128, CV_32F);
  for (int r = 0; r < n; ++r) {
    float* row = d.ptr<float>(r);
    for (int c = 0; c < 128; ++c) row[c] = g(*rng);
    cv::normalize(d.row(r), d.row(r), 512.0, 0.0, cv::NORM_L2);
  }
  return d;
}

}  // namespace dslam::test
