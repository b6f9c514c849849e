#include "render/paths.h"

#include <cmath>

#include <Eigen/Geometry>

namespace dslam::tools {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPlaneHeightM = 0.56;  // plane height above the table top at v = 0

const std::vector<LissajousPath>& Paths() {
  static const std::vector<LissajousPath> paths = {
      {'A', -0.28, -0.23, 0.12, 0.07, 12.0, 19.0, 0.0, 0.0},
      {'B', 0.28, -0.23, 0.12, 0.07, 13.0, 17.0, kPi, 0.5 * kPi},
      {'C', 0.00, 0.32, 0.13, 0.05, 14.0, 18.0, 0.0, -0.5 * kPi},
  };
  return paths;
}

}  // namespace

const std::vector<SequenceSpec>& Sequences() {
  static const std::vector<SequenceSpec> sequences = {
      {"S01-A-0", 'A', 0.0, 1000.0},   {"S01-A-P20", 'A', 20.0, 2000.0},
      {"S01-B-0", 'B', 0.0, 3000.0},   {"S01-B-N20", 'B', -20.0, 4000.0},
      {"S01-C-0", 'C', 0.0, 5000.0},
  };
  return sequences;
}

common::Result<SequenceSpec> FindSequence(const std::string& name) {
  for (const SequenceSpec& s : Sequences()) {
    if (s.name == name) return s;
  }
  std::string known;
  for (const SequenceSpec& s : Sequences()) known += " " + s.name;
  return common::Status::Error("unknown sequence '" + name + "'; known:" + known);
}

const LissajousPath& PathFor(char name) {
  for (const LissajousPath& p : Paths()) {
    if (p.name == name) return p;
  }
  LOG(FATAL) << "unknown path " << name;
  return Paths().front();
}

common::PinholeCamera DefaultCamera(int width, int height) {
  common::PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 525.0 * width / 640.0;
  camera.cx = 0.5 * width - 0.5;
  camera.cy = 0.5 * height - 0.5;
  return camera;
}

common::Rigid3d WorldFromCam(const SequenceSpec& sequence, double t_s) {
  const LissajousPath& p = PathFor(sequence.path);
  const double theta = kPlaneInclinationDeg * kPi / 180.0;
  const Eigen::Vector3d e_u(1, 0, 0);
  const Eigen::Vector3d e_v(0, std::cos(theta), std::sin(theta));
  const double u = p.centre_u_m + p.amplitude_u_m * std::sin(2 * kPi * t_s / p.period_u_s +
                                                              p.phase_u_rad);
  const double v = p.centre_v_m + p.amplitude_v_m * std::sin(2 * kPi * t_s / p.period_v_s +
                                                              p.phase_v_rad);
  const Eigen::Vector3d position = Eigen::Vector3d(0, 0, kPlaneHeightM) + u * e_u + v * e_v;
  // Camera axes in the world: x along e_u, z into the plane (down, towards +y), y = z x x.
  const Eigen::Vector3d z_axis(0, std::sin(theta), -std::cos(theta));
  const Eigen::Vector3d x_axis = e_u;
  const Eigen::Vector3d y_axis = z_axis.cross(x_axis);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x_axis, y_axis, z_axis;
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(sequence.roll_deg * kPi / 180.0, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  return common::Rigid3d(Eigen::Quaterniond(world_from_cam_rotation * roll), position);
}

}  // namespace dslam::tools
