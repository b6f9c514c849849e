// Camera paths of the synthetic DIST-Mono-like dataset. A CNC-like carriage moves the
// camera on a plane inclined 15 degrees above the table (about 0.5-0.65 m high), the
// optical axis perpendicular to that plane, along smooth Lissajous sweeps (a few cm/s,
// up to about 7 cm/s). Paths A, B, C cover different parts of the table with roughly 10%
// overlap and start at different points; the rolled sequences turn the camera about its
// optical axis. All sequences share the scene's world frame (see scene.h).
#pragma once

#include <string>
#include <vector>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/geometry/rigid3.h"

namespace dslam::tools {

constexpr double kFullDurationS = 240.0;
constexpr double kFullFps = 60.0;
constexpr double kPlaneInclinationDeg = 15.0;

struct LissajousPath {
  char name = 'A';
  double centre_u_m = 0, centre_v_m = 0;  // in the inclined plane
  double amplitude_u_m = 0.12, amplitude_v_m = 0.07;
  double period_u_s = 12.0, period_v_s = 19.0;
  double phase_u_rad = 0, phase_v_rad = 0;
};

// What the camera does on top of the carriage's path.
enum class CameraMotion {
  kCnc,       // orientation fixed (the DIST-Mono sequences)
  kFastPans,  // quick pans away and back (yaw, then tilt), peaking at ~5 deg per 30 fps frame
  kHandheld,  // hand shake: band-limited rotation (~2 deg) and translation (~4 mm) jitter
  kDriving,   // no carriage: forward along a circle, looking ahead and down (DrivingPose)
};

struct SequenceSpec {
  std::string name;  // e.g. "S01-A-P20"
  char path = 'A';
  // Rotation of the camera about its optical axis; positive = clockwise as seen by the
  // viewer looking through the camera (the image content turns counter-clockwise).
  double roll_deg = 0.0;
  // Clock of the recording: each sequence starts at its own offset, so trajectories of
  // several sequences can be scored against one concatenated ground-truth file.
  double time_offset_s = 0.0;
  CameraMotion motion = CameraMotion::kCnc;
};

// S01-A-0, S01-A-P20, S01-B-0, S01-B-N20, S01-C-0: the DIST-Mono-like set.
const std::vector<SequenceSpec>& Sequences();
// Harder motion over the same scene and paths, for tracking tests (docs/dataset.md):
// S01-A-PAN (fast pans), S01-B-HAND (handheld shake; render it with --blur), S01-D-TURN
// (driving through a turn).
const std::vector<SequenceSpec>& MotionSequences();
// Pans: the first starts here (after a smooth start that lets the map initialise), one
// every kPanPeriodS, each lasting kPanDurationS, kPanAmplitudeDeg away and back.
constexpr double kPanStartS = 2.0;
constexpr double kPanPeriodS = 2.0;
constexpr double kPanDurationS = 0.6;
constexpr double kPanAmplitudeDeg = 30.0;
// Driving: the camera rides kDriveHeightM above the table top on a circle of kDriveRadiusM
// about the table's centre at kDriveSpeedMps, looking along its way and kDrivePitchDeg
// down: forward motion that turns 18 deg a second (0.6 deg a 30 fps frame), the rotation
// about three times the translation's parallax on the table 0.7 m ahead (a car turning at a
// crossing: KITTI 07's first turn, 3.4 deg and 0.3 m a 10 Hz frame at about 15 m, has 3x).
constexpr double kDriveHeightM = 0.35;
constexpr double kDriveRadiusM = 0.25;
constexpr double kDriveSpeedMps = 0.08;
constexpr double kDrivePitchDeg = 30.0;
// Looks in both sets.
common::Result<SequenceSpec> FindSequence(const std::string& name);
const LissajousPath& PathFor(char name);

// 640x480 -> fx = fy = 525, principal point at the image centre; other sizes scale fx.
common::PinholeCamera DefaultCamera(int width = 640, int height = 480);

// Camera-to-world pose (camera: x right, y down, z forward) at time t_s.
common::Rigid3d WorldFromCam(const SequenceSpec& sequence, double t_s);

}  // namespace dslam::tools
