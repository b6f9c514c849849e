#include "enode/ar/object_placement.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

namespace dslam::enode {

common::Result<common::VirtualObject> PlaceOnSurface(const common::Keyframe& kf,
                                                     const common::Sim3d& cam_from_map,
                                                     const common::PinholeCamera& camera,
                                                     const Eigen::Vector2d& pixel,
                                                     const PlacementOptions& options,
                                                     std::optional<double> size_rel) {
  if (kf.inv_depth.empty() || kf.inv_depth.type() != CV_32FC1)
    return common::Status::Error("placement: keyframe has no depth");
  std::vector<Eigen::Vector3d> points_in_kf;
  for (int y = 0; y < kf.inv_depth.rows; ++y) {
    const float* d = kf.inv_depth.ptr<float>(y);
    for (int x = 0; x < kf.inv_depth.cols; ++x)
      if (d[x] > 0) points_in_kf.push_back(kf.camera.Unproject(Eigen::Vector2d(x, y)) / d[x]);
  }
  return PlaceOnPoints(points_in_kf, kf.id, cam_from_map * kf.map_from_kf, camera, pixel, options,
                       size_rel);
}

common::Result<common::VirtualObject> PlaceOnPoints(const std::vector<Eigen::Vector3d>& points_in_kf,
                                                    common::KeyframeId anchor,
                                                    const common::Sim3d& cam_from_kf,
                                                    const common::PinholeCamera& camera,
                                                    const Eigen::Vector2d& pixel,
                                                    const PlacementOptions& options,
                                                    std::optional<double> size_rel) {
  struct Near {
    Eigen::Vector3d in_kf;
    double weight;  // closeness to the pixel
  };
  std::vector<Near> near;
  const double r2 = options.radius_px * options.radius_px;
  const double sigma2 = 0.25 * r2;  // weight: Gaussian in pixel distance, sigma = radius / 2
  std::vector<double> depths;
  for (const Eigen::Vector3d& in_kf : points_in_kf) {
    const Eigen::Vector3d in_cam = cam_from_kf * in_kf;
    if (in_cam.z() <= 1e-9) continue;
    const double d2 = (camera.Project(in_cam) - pixel).squaredNorm();
    if (d2 > r2) continue;
    near.push_back({in_kf, std::exp(-0.5 * d2 / sigma2)});
    depths.push_back(in_cam.z());
  }
  if (static_cast<int>(near.size()) < options.min_points)
    return common::Status::Error("placement: no mapped surface under the cursor (" +
                                 std::to_string(near.size()) + " points)");
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double tolerance = options.plane_tolerance_rel * depths[depths.size() / 2];

  // The surface: the plane through three of the points that the most points near the pixel
  // (by weight) lie on, so that at an object's edge the surface under the pixel wins over
  // the one beside it instead of a plane fitted through both. Hypotheses from a fixed seed:
  // the same points place the same object.
  const auto fit = [&](const std::vector<bool>& on, Eigen::Vector3d* mean, Eigen::Vector3d* normal) {
    double total = 0;
    *mean = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < near.size(); ++i)
      if (on[i]) {
        *mean += near[i].weight * near[i].in_kf;
        total += near[i].weight;
      }
    *mean /= total;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < near.size(); ++i)
      if (on[i]) cov += near[i].weight * (near[i].in_kf - *mean) * (near[i].in_kf - *mean).transpose();
    *normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  };
  const auto inliers = [&](const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                           std::vector<bool>* on) {
    double weight = 0;
    int count = 0;
    for (size_t i = 0; i < near.size(); ++i) {
      (*on)[i] = std::abs(normal.dot(near[i].in_kf - point)) <= tolerance;
      if ((*on)[i]) weight += near[i].weight, ++count;
    }
    return std::make_pair(weight, count);
  };
  std::mt19937 rng(1);
  std::uniform_int_distribution<size_t> pick(0, near.size() - 1);
  std::vector<bool> best(near.size(), false), on(near.size(), false);
  double best_weight = -1;
  for (int h = 0; h < options.plane_hypotheses; ++h) {
    const Eigen::Vector3d& a = near[pick(rng)].in_kf;
    const Eigen::Vector3d& b = near[pick(rng)].in_kf;
    const Eigen::Vector3d& c = near[pick(rng)].in_kf;
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12) continue;
    if (const double w = inliers(a, n.normalized(), &on).first; w > best_weight) {
      best_weight = w;
      best.swap(on);
    }
  }
  if (best_weight < 0 || std::count(best.begin(), best.end(), true) < 3)
    return common::Status::Error("placement: surface too noisy");
  Eigen::Vector3d mean, normal;
  fit(best, &mean, &normal);
  if (inliers(mean, normal, &on).second >= 3) fit(on, &mean, &normal);  // once more on its own set
  // Normal towards the viewing camera (in keyframe coordinates).
  const Eigen::Vector3d cam_centre_in_kf = cam_from_kf.Inverse().translation;
  if (normal.dot(cam_centre_in_kf - mean) < 0) normal = -normal;
  // The surface point under the pixel: intersect the viewing ray with the fitted plane.
  const common::Sim3d kf_from_cam = cam_from_kf.Inverse();
  const Eigen::Vector3d ray_dir = kf_from_cam.rotation * camera.Unproject(pixel).normalized();
  const double denom = normal.dot(ray_dir);
  Eigen::Vector3d anchor_point = mean;
  if (std::abs(denom) > 1e-6) {
    const double t = normal.dot(mean - cam_centre_in_kf) / denom;
    if (t > 0) anchor_point = cam_centre_in_kf + t * ray_dir;
  }
  // Orientation: z = normal, x = the keyframe's x axis projected on the plane.
  Eigen::Vector3d x_axis = Eigen::Vector3d::UnitX() - normal * normal.x();
  if (x_axis.norm() < 1e-6) x_axis = Eigen::Vector3d::UnitY() - normal * normal.y();
  x_axis.normalize();
  Eigen::Matrix3d r;
  r.col(0) = x_axis;
  r.col(1) = normal.cross(x_axis);
  r.col(2) = normal;
  common::VirtualObject object;
  object.anchor = anchor;
  object.anchor_from_object = common::Sim3d(Eigen::Quaterniond(r), anchor_point, 1.0);
  object.size = size_rel.value_or(options.size_rel_depth) * anchor_point.norm();
  return object;
}

}  // namespace dslam::enode
