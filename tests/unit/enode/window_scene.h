// Test and benchmark helper: keyframes of a textured plane along a sideways path, with
// exact images and inverse depths, as a local window (photometric_window.h). Fixed seeds.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "enode/window/photometric_window.h"
#include "textured_plane.h"

namespace dslam::enode::testing {

using common::Rigid3d;

inline Rigid3d Pose(double x, double y, double yaw_deg) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  return Rigid3d(q, Eigen::Vector3d(x, y, 0.0));
}

inline Rigid3d Perturb(const Rigid3d& pose, double trans, double rot_rad, std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix<double, 6, 1> xi;
  for (int i = 0; i < 3; ++i) xi(i) = trans * n(*rng);
  for (int i = 3; i < 6; ++i) xi(i) = rot_rad * n(*rng);
  return Rigid3d::Exp(xi) * pose;
}

struct Scene {
  TexturedPlane plane{Eigen::Vector3d(0.2, -0.1, 1.0), 3.0};
  common::PinholeCamera camera = TexturedPlane::Camera(320, 240);
  std::vector<Rigid3d> truth;
  std::vector<std::vector<float>> inv_depth;
  std::vector<WindowKeyframe> kfs;
};

// Keyframes along a sideways path; the first `fixed` are held; hosted points' inverse depth
// gets relative noise `depth_noise`; the images of keyframe `dark` are dimmed; a camera
// `width` pixels wide (4:3).
inline Scene MakeScene(int n, int fixed, double depth_noise, int dark = -1, int width = 320,
                       const WindowOptions& opt = WindowOptions()) {
  Scene s;
  s.camera = TexturedPlane::Camera(width, width * 3 / 4);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int k = 0; k < n; ++k) {
    const Rigid3d pose = Pose(0.12 * k, 0.03 * k, 1.5 * k);
    s.truth.push_back(pose);
    cv::Mat img = s.plane.Render(s.camera, pose);
    if (k == dark) img.convertTo(img, CV_8UC1, 0.8, 10.0);
    WindowKeyframe kf;
    kf.pyramid = std::make_shared<common::ImagePyramid>(img, 3);
    kf.world_from_kf = pose;
    kf.fixed = k < fixed;
    s.inv_depth.push_back(s.plane.InvDepth(s.camera, pose));
    std::vector<float> var(s.inv_depth.back().size());
    for (size_t i = 0; i < var.size(); ++i) {
      const float d = s.inv_depth.back()[i];
      var[i] = d > 0.f ? static_cast<float>(std::pow(0.1 * d, 2)) : 0.f;
    }
    kf.points = SelectWindowPoints(*kf.pyramid, s.inv_depth.back(), var, opt);
    for (WindowPoint& p : kf.points) p.inv_depth *= 1.0 + depth_noise * noise(rng);
    s.kfs.push_back(std::move(kf));
  }
  return s;
}

}  // namespace dslam::enode::testing
