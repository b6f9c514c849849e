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

// Pan angle at t: raised-cosine bursts away and back; the k-th burst turns about the
// camera's y axis (yaw) for even k and its x axis (tilt) for odd k, alternating sides.
Eigen::Matrix3d PanRotation(double t_s) {
  if (t_s < kPanStartS) return Eigen::Matrix3d::Identity();
  const int k = static_cast<int>((t_s - kPanStartS) / kPanPeriodS);
  const double tau = t_s - kPanStartS - k * kPanPeriodS;
  if (tau >= kPanDurationS) return Eigen::Matrix3d::Identity();
  const double sign = (k / 2) % 2 == 0 ? 1.0 : -1.0;
  const double angle = sign * kPanAmplitudeDeg * kPi / 180.0 * 0.5 *
                       (1.0 - std::cos(2.0 * kPi * tau / kPanDurationS));
  const Eigen::Vector3d axis = k % 2 == 0 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

// Hand shake: per axis a sum of sinusoids at incommensurate frequencies (1.3-7.1 Hz),
// amplitudes falling with frequency; fixed phases, so the sequence is reproducible.
struct Shake {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation_m;
};
Shake HandShake(double t_s) {
  constexpr double kFreqHz[4] = {1.3, 2.9, 4.7, 7.1};
  constexpr double kRotDeg[4] = {1.2, 0.6, 0.3, 0.15};
  constexpr double kTransM[4] = {0.003, 0.0015, 0.0006, 0.0003};
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), d = Eigen::Vector3d::Zero();
  for (int axis = 0; axis < 3; ++axis) {
    for (int f = 0; f < 4; ++f) {
      const double phase = 0.7 * axis + 1.9 * f + 0.3 * axis * f;
      const double freq = kFreqHz[f] * (1.0 + 0.11 * axis);
      const double s = std::sin(2.0 * kPi * freq * t_s + phase);
      w(axis) += kRotDeg[f] * kPi / 180.0 * s;
      d(axis) += kTransM[f] * std::sin(2.0 * kPi * freq * t_s + phase + 1.0);
    }
  }
  // A shake that starts gently: the first second lets the map initialise.
  const double ramp = std::min(1.0, t_s / 1.0);
  w *= ramp;
  d *= ramp;
  const double angle = w.norm();
  const Eigen::Matrix3d R = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                      : Eigen::Matrix3d::Identity();
  return {R, d};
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

const std::vector<SequenceSpec>& MotionSequences() {
  static const std::vector<SequenceSpec> sequences = {
      {"S01-A-PAN", 'A', 0.0, 6000.0, CameraMotion::kFastPans},
      {"S01-B-HAND", 'B', 0.0, 7000.0, CameraMotion::kHandheld},
      {"S01-D-TURN", 'A', 0.0, 8000.0, CameraMotion::kDriving},
  };
  return sequences;
}

common::Result<SequenceSpec> FindSequence(const std::string& name) {
  for (const auto* set : {&Sequences(), &MotionSequences()})
    for (const SequenceSpec& s : *set)
      if (s.name == name) return s;
  std::string known;
  for (const auto* set : {&Sequences(), &MotionSequences()})
    for (const SequenceSpec& s : *set) known += " " + s.name;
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
  if (sequence.motion == CameraMotion::kDriving) {
    // Counter-clockwise seen from above: the centre of the turn on the camera's left.
    const double phi = kDriveSpeedMps * t_s / kDriveRadiusM;
    const Eigen::Vector3d position(kDriveRadiusM * std::cos(phi), kDriveRadiusM * std::sin(phi),
                                   kDriveHeightM);
    const Eigen::Vector3d ahead(-std::sin(phi), std::cos(phi), 0.0);
    const double pitch = kDrivePitchDeg * kPi / 180.0;
    const Eigen::Vector3d z_axis = std::cos(pitch) * ahead - std::sin(pitch) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d x_axis = ahead.cross(Eigen::Vector3d::UnitZ());  // right, outwards
    const Eigen::Vector3d y_axis = z_axis.cross(x_axis);                     // down
    Eigen::Matrix3d world_from_cam_rotation;
    world_from_cam_rotation << x_axis, y_axis, z_axis;
    return common::Rigid3d(Eigen::Quaterniond(world_from_cam_rotation), position);
  }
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
  Eigen::Matrix3d cam_motion = Eigen::Matrix3d::Identity();
  Eigen::Vector3d shake_m = Eigen::Vector3d::Zero();
  if (sequence.motion == CameraMotion::kFastPans) cam_motion = PanRotation(t_s);
  if (sequence.motion == CameraMotion::kHandheld) {
    const Shake shake = HandShake(t_s);
    cam_motion = shake.rotation;
    shake_m = world_from_cam_rotation * shake.translation_m;
  }
  return common::Rigid3d(Eigen::Quaterniond(world_from_cam_rotation * cam_motion * roll),
                         position + shake_m);
}

}  // namespace dslam::tools
