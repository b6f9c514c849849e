#include "enode/ar/ar_renderer.h"

#include <algorithm>
#include <array>

#include <opencv2/imgproc.hpp>

namespace dslam::enode {

std::vector<Eigen::Vector3d> CubeCorners(double size) {
  const double h = 0.5 * size;
  std::vector<Eigen::Vector3d> c;
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) c.emplace_back(x ? h : -h, y ? h : -h, z ? size : 0.0);
  return c;
}

std::optional<Eigen::Vector2d> ProjectObjectOrigin(const common::PinholeCamera& camera,
                                                   const common::Sim3d& cam_from_map,
                                                   const PlacedObject& object) {
  const Eigen::Vector3d p = cam_from_map * object.map_from_object.translation;
  if (p.z() <= 1e-9) return std::nullopt;
  return camera.Project(p);
}

namespace {

struct Face {
  std::array<int, 4> corners;
  double depth;
  double shade;
};

constexpr std::array<std::array<int, 4>, 6> kFaces = {{
    {0, 1, 3, 2},  // bottom (z = 0)
    {4, 5, 7, 6},  // top
    {0, 1, 5, 4},  // y = -h
    {2, 3, 7, 6},  // y = +h
    {0, 2, 6, 4},  // x = -h
    {1, 3, 7, 5},  // x = +h
}};

}  // namespace

void RenderObjects(cv::Mat& bgr, const common::PinholeCamera& camera,
                   const common::Sim3d& cam_from_map, const std::vector<PlacedObject>& objects) {
  // Objects far first.
  std::vector<std::pair<double, const PlacedObject*>> order;
  for (const auto& o : objects) {
    if (o.object.removed) continue;
    const double z = (cam_from_map * o.map_from_object.translation).z();
    if (z > 1e-6) order.push_back({z, &o});
  }
  std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first > b.first; });

  for (const auto& [z, o] : order) {
    const common::Sim3d cam_from_object = cam_from_map * o->map_from_object;
    const auto corners = CubeCorners(o->object.size);
    std::vector<Eigen::Vector3d> in_cam;
    bool visible = true;
    for (const auto& c : corners) {
      in_cam.push_back(cam_from_object * c);
      if (in_cam.back().z() <= 1e-6) visible = false;
    }
    if (!visible) continue;
    std::vector<cv::Point> px;
    for (const auto& p : in_cam) {
      const Eigen::Vector2d uv = camera.Project(p);
      px.emplace_back(cvRound(uv.x() * 16), cvRound(uv.y() * 16));  // 4 fractional bits
    }
    const Eigen::Vector3d centre = cam_from_object * Eigen::Vector3d(0, 0, 0.5 * o->object.size);
    std::vector<Face> faces;
    for (const auto& f : kFaces) {
      const Eigen::Vector3d a = in_cam[f[0]], b = in_cam[f[1]], c = in_cam[f[2]];
      Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      const Eigen::Vector3d mid = 0.25 * (in_cam[f[0]] + in_cam[f[1]] + in_cam[f[2]] + in_cam[f[3]]);
      if (n.dot(mid - centre) < 0) n = -n;  // outward
      if (n.dot(mid) >= 0) continue;        // facing away from the camera
      faces.push_back({f, mid.z(), 0.45 + 0.55 * std::abs(n.dot(mid.normalized()))});
    }
    std::sort(faces.begin(), faces.end(), [](const Face& x, const Face& y) { return x.depth > y.depth; });
    const uint32_t rgba = o->object.rgba;
    const double r = (rgba >> 24) & 0xff, g = (rgba >> 16) & 0xff, b = (rgba >> 8) & 0xff;
    for (const auto& f : faces) {
      std::vector<cv::Point> poly = {px[f.corners[0]], px[f.corners[1]], px[f.corners[2]],
                                     px[f.corners[3]]};
      cv::fillConvexPoly(bgr, poly, cv::Scalar(b * f.shade, g * f.shade, r * f.shade), cv::LINE_AA, 4);
      cv::polylines(bgr, poly, true, cv::Scalar(20, 20, 20), 1, cv::LINE_AA, 4);
    }
  }
}

}  // namespace dslam::enode
