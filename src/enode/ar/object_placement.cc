#include "enode/ar/object_placement.h"

#include <algorithm>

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
    double depth_in_cam;
  };
  std::vector<Near> near;
  const double r2 = options.radius_px * options.radius_px;
  for (const Eigen::Vector3d& in_kf : points_in_kf) {
    const Eigen::Vector3d in_cam = cam_from_kf * in_kf;
    if (in_cam.z() <= 1e-9) continue;
    if ((camera.Project(in_cam) - pixel).squaredNorm() <= r2) near.push_back({in_kf, in_cam.z()});
  }
  if (static_cast<int>(near.size()) < options.min_points)
    return common::Status::Error("placement: no mapped surface under the cursor (" +
                                 std::to_string(near.size()) + " points)");
  // Keep the front-most surface: points within 10% of the median depth.
  std::vector<double> depths;
  for (const auto& n : near) depths.push_back(n.depth_in_cam);
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double median = depths[depths.size() / 2];
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pts;
  for (const auto& n : near)
    if (std::abs(n.depth_in_cam - median) < 0.1 * median) pts.push_back(n.in_kf);
  if (static_cast<int>(pts.size()) < 3) return common::Status::Error("placement: surface too noisy");
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d normal = eig.eigenvectors().col(0);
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
