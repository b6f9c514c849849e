#include "enode/viewer/map_snapshot.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::enode {
namespace {

const cv::Scalar kBackground(28, 28, 28);
const cv::Scalar kEdge(150, 150, 150);
const cv::Scalar kCurrent(255, 255, 255);

// Where the pictures look from: the scene's centre, its dominant plane's axes and size.
struct ViewFrame {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX();  // screen right in the top view
  Eigen::Vector3d y = Eigen::Vector3d::UnitY();  // screen up in the top view
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // towards the viewer of the top view
  double radius = 1.0;
};

ViewFrame FrameOf(const MapScene& scene) {
  ViewFrame f;
  std::vector<Eigen::Vector3d> pts;
  const size_t stride = std::max<size_t>(1, scene.points.size() / 20000);
  for (size_t i = 0; i < scene.points.size(); i += stride) pts.push_back(scene.points[i].cast<double>());
  for (const SceneKeyframe& k : scene.keyframes) pts.push_back(k.map_from_kf.translation);
  if (pts.empty()) return f;
  for (const auto& p : pts) f.centre += p;
  f.centre /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - f.centre) * (p - f.centre).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
  if (pts.size() >= 3 && eig.info() == Eigen::Success) {
    f.n = eig.eigenvectors().col(0).normalized();
    f.x = eig.eigenvectors().col(2).normalized();
  }
  Eigen::Vector3d towards_cameras = Eigen::Vector3d::Zero();
  for (const SceneKeyframe& k : scene.keyframes) towards_cameras += k.map_from_kf.translation - f.centre;
  if (towards_cameras.dot(f.n) < 0) f.n = -f.n;
  f.y = f.n.cross(f.x).normalized();
  std::vector<double> r;
  for (const auto& p : pts) r.push_back((p - f.centre).norm());
  std::sort(r.begin(), r.end());
  f.radius = std::max(1e-6, r[std::min(r.size() - 1, r.size() * 97 / 100)]);
  return f;
}

// A pinhole (perspective) or orthographic camera over the frame: pixel and depth of a point.
struct ViewCamera {
  Eigen::Matrix3d rotation;  // rows: screen x (right), screen y (down), forward
  Eigen::Vector3d eye;
  double f = 1, cx = 0, cy = 0;
  bool orthographic = false;

  bool Project(const Eigen::Vector3d& p, cv::Point2d* px, double* depth) const {
    const Eigen::Vector3d q = rotation * (p - eye);
    if (!orthographic && q.z() < 1e-6) return false;
    const double s = orthographic ? f : f / q.z();
    *px = cv::Point2d(cx + s * q.x(), cy + s * q.y());
    *depth = q.z();
    return true;
  }
};

ViewCamera TopCamera(const ViewFrame& f, cv::Size size) {
  ViewCamera c;
  c.orthographic = true;
  c.rotation.row(0) = f.x.transpose();
  c.rotation.row(1) = -f.y.transpose();
  c.rotation.row(2) = -f.n.transpose();
  c.eye = f.centre + 3 * f.radius * f.n;
  c.f = 0.45 * std::min(size.width, size.height) / f.radius;
  c.cx = size.width / 2.0;
  c.cy = size.height / 2.0;
  return c;
}

ViewCamera PerspectiveCamera(const ViewFrame& f, cv::Size size) {
  ViewCamera c;
  // Above the cameras' side of the plane and behind the scene's "bottom" edge, 35 degrees up.
  const Eigen::Vector3d dir = (0.8 * f.n - 0.6 * f.y).normalized();
  c.eye = f.centre + 2.6 * f.radius * dir;
  const Eigen::Vector3d z = (f.centre - c.eye).normalized();
  const Eigen::Vector3d y = -(f.n - f.n.dot(z) * z).normalized();
  const Eigen::Vector3d x = y.cross(z);
  c.rotation.row(0) = x.transpose();
  c.rotation.row(1) = y.transpose();
  c.rotation.row(2) = z.transpose();
  c.f = 0.9 * size.width;
  c.cx = size.width / 2.0;
  c.cy = size.height / 2.0;
  return c;
}

void DrawFrustum(cv::Mat& image, const ViewCamera& view, const common::Sim3d& map_from_cam,
                 const common::PinholeCamera& camera, double size, const cv::Scalar& colour,
                 int thickness) {
  const double w = camera.width > 0 ? camera.width : 640, h = camera.height > 0 ? camera.height : 480;
  common::PinholeCamera cam = camera;
  if (cam.fx <= 0) cam.fx = cam.fy = 500, cam.cx = w / 2, cam.cy = h / 2;
  const Eigen::Vector3d corners_px[4] = {{0, 0, 1}, {w, 0, 1}, {w, h, 1}, {0, h, 1}};
  cv::Point2d apex, c[4];
  double depth;
  // map_from_cam carries the keyframe's scale; undo it so all frustums have one size.
  const double s = map_from_cam.scale > 0 ? map_from_cam.scale : 1.0;
  if (!view.Project(map_from_cam.translation, &apex, &depth)) return;
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector3d ray = cam.Unproject(corners_px[i].head<2>());
    ray *= size / s;
    if (!view.Project(map_from_cam * ray, &c[i], &depth)) return;
  }
  for (int i = 0; i < 4; ++i) {
    cv::line(image, apex, c[i], colour, thickness, cv::LINE_AA);
    cv::line(image, c[i], c[(i + 1) % 4], colour, thickness, cv::LINE_AA);
  }
}

cv::Mat Render(const MapScene& scene, const ViewCamera& view, const ViewFrame& frame,
               const SnapshotOptions& o, const std::string& kind) {
  cv::Mat image(o.size, CV_8UC3, kBackground);
  cv::Mat zbuf(o.size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::max()));
  std::vector<cv::Vec3b> colours;
  for (size_t s = 0; s <= scene.owners.size(); ++s) {
    const cv::Scalar c = OwnerPalette(static_cast<int>(s)).points;
    colours.push_back(cv::Vec3b(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                                static_cast<uint8_t>(c[2])));
  }
  const int radius = view.orthographic ? 1 : 1;
  for (size_t i = 0; i < scene.points.size(); ++i) {
    cv::Point2d px;
    double depth;
    if (!view.Project(scene.points[i].cast<double>(), &px, &depth)) continue;
    const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
    for (int dv = -radius + 1; dv <= radius; ++dv)
      for (int du = -radius + 1; du <= radius; ++du) {
        const int x = u + du, y = v + dv;
        if (x < 0 || y < 0 || x >= o.size.width || y >= o.size.height) continue;
        float& z = zbuf.at<float>(y, x);
        if (depth < z) {
          z = static_cast<float>(depth);
          image.at<cv::Vec3b>(y, x) = colours[std::min<size_t>(scene.point_slot[i], colours.size() - 1)];
        }
      }
  }
  cv::Point2d a, b;
  double depth;
  if (o.draw_edges)
    for (const auto& [p, q] : scene.edges)
      if (view.Project(p, &a, &depth) && view.Project(q, &b, &depth))
        cv::line(image, a, b, kEdge, 1, cv::LINE_AA);
  const double frustum = 0.06 * frame.radius;
  for (const SceneKeyframe& k : scene.keyframes)
    DrawFrustum(image, view, k.map_from_kf, k.camera, frustum,
                OwnerPalette(scene.Slot(k.owner)).frustum, 1);
  if (scene.current_camera && !scene.keyframes.empty())
    DrawFrustum(image, view, *scene.current_camera, scene.keyframes.back().camera, 1.6 * frustum,
                kCurrent, 2);

  // Legend.
  int y = 22;
  const std::string title = (o.title.empty() ? "map of node " + std::to_string(scene.own_node) : o.title) +
                            " (" + kind + ")";
  cv::putText(image, title, {12, y}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(235, 235, 235), 1,
              cv::LINE_AA);
  for (size_t s = 0; s < scene.owners.size(); ++s) {
    y += 22;
    const uint32_t owner = scene.owners[s];
    const OwnerColours c = OwnerPalette(static_cast<int>(s));
    cv::rectangle(image, cv::Rect(12, y - 12, 14, 14), c.points, cv::FILLED);
    cv::rectangle(image, cv::Rect(12, y - 12, 14, 14), c.frustum, 2);
    const auto kfs = scene.keyframes_per_owner.find(owner);
    const auto pts = scene.points_per_owner.find(owner);
    const std::string text =
        "node " + std::to_string(owner) + (s == 0 ? " (own)" : " (peer)") + ": " +
        std::to_string(kfs == scene.keyframes_per_owner.end() ? 0 : kfs->second) + " keyframes, " +
        std::to_string(pts == scene.points_per_owner.end() ? 0 : pts->second) + " points";
    cv::putText(image, text, {34, y}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(220, 220, 220), 1,
                cv::LINE_AA);
  }
  if (scene.current_camera) {
    y += 22;
    cv::putText(image, "white: current camera", {12, y}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kCurrent, 1,
                cv::LINE_AA);
  }
  return image;
}

}  // namespace

cv::Mat RenderTopView(const MapScene& scene, const SnapshotOptions& options) {
  const ViewFrame frame = FrameOf(scene);
  return Render(scene, TopCamera(frame, options.size), frame, options, "from above");
}

cv::Mat RenderPerspectiveView(const MapScene& scene, const SnapshotOptions& options) {
  const ViewFrame frame = FrameOf(scene);
  return Render(scene, PerspectiveCamera(frame, options.size), frame, options, "perspective");
}

ViewPoint PerspectiveViewPoint(const MapScene& scene) {
  const ViewFrame frame = FrameOf(scene);
  const ViewCamera c = PerspectiveCamera(frame, {960, 720});
  return {c.eye, frame.centre, -c.rotation.row(1).transpose(), frame.radius};
}

common::Status WriteMapSnapshots(const MapScene& scene, const std::string& dir,
                                 const std::string& name, const SnapshotOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  for (const auto& [suffix, image] :
       {std::pair<std::string, cv::Mat>{"_top.png", RenderTopView(scene, options)},
        std::pair<std::string, cv::Mat>{"_perspective.png", RenderPerspectiveView(scene, options)}}) {
    const std::string path = dir + "/" + name + suffix;
    bool ok = false;
    try {
      ok = cv::imwrite(path, image);
    } catch (const cv::Exception& e) {
      return common::Status::Error("cannot write " + path + ": " + e.what());
    }
    if (!ok) return common::Status::Error("cannot write " + path);
  }
  return common::Status::Ok();
}

}  // namespace dslam::enode
