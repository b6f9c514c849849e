// Camera paths: smooth CNC-like speeds, sideways motion from the first second, plausible
// heights, the rolled sequences, and a scene that always fills the image.
#include <cmath>

#include <gtest/gtest.h>

#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::tools {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(RenderPathsTest, SpeedsAreCncLike) {
  for (const SequenceSpec& s : Sequences()) {
    double max_speed = 0.0, length = 0.0;
    constexpr double kDt = 0.01;
    Eigen::Vector3d previous = WorldFromCam(s, 0.0).translation;
    for (double t = kDt; t <= kFullDurationS; t += kDt) {
      const Eigen::Vector3d p = WorldFromCam(s, t).translation;
      max_speed = std::max(max_speed, (p - previous).norm() / kDt);
      length += (p - previous).norm();
      previous = p;
    }
    EXPECT_LT(max_speed, 0.10) << s.name;
    EXPECT_GT(length / kFullDurationS, 0.02) << s.name;
  }
}

TEST(RenderPathsTest, FirstSecondMovesSideways) {
  const common::PinholeCamera camera = DefaultCamera();
  for (const SequenceSpec& s : Sequences()) {
    const common::Rigid3d first = WorldFromCam(s, 0.0);
    const Eigen::Vector3d moved = first.Inverse() * WorldFromCam(s, 1.0).translation;
    EXPECT_GT(std::hypot(moved.x(), moved.y()), 0.03) << s.name;
    EXPECT_LT(std::abs(moved.z()), 0.5 * std::hypot(moved.x(), moved.y())) << s.name;
    // A few pixels per frame at 30 fps for a point 0.55 m away.
    const double px_per_frame = camera.fx * std::hypot(moved.x(), moved.y()) / 0.55 / 30.0;
    EXPECT_GT(px_per_frame, 1.0) << s.name;
    EXPECT_LT(px_per_frame, 6.0) << s.name;
  }
}

TEST(RenderPathsTest, CameraLooksDownFromTableHeight) {
  for (const SequenceSpec& s : Sequences()) {
    for (double t = 0; t <= kFullDurationS; t += 5.0) {
      const common::Rigid3d pose = WorldFromCam(s, t);
      EXPECT_GT(pose.translation.z(), 0.45) << s.name;
      EXPECT_LT(pose.translation.z(), 0.8) << s.name;
      const Eigen::Vector3d forward = pose.rotation * Eigen::Vector3d::UnitZ();
      EXPECT_LT(forward.z(), -0.9) << s.name;  // within ~25 degrees of straight down
    }
  }
}

TEST(RenderPathsTest, RolledSequencesTurnAboutTheOpticalAxis) {
  const struct {
    const char* rolled;
    const char* upright;
    double roll_deg;
  } cases[] = {{"S01-A-P20", "S01-A-0", 20.0}, {"S01-B-N20", "S01-B-0", -20.0}};
  for (const auto& c : cases) {
    for (double t : {0.0, 17.0}) {
      const common::Rigid3d upright_from_rolled =
          WorldFromCam(FindSequence(c.upright).value(), t).Inverse() *
          WorldFromCam(FindSequence(c.rolled).value(), t);
      EXPECT_LT(upright_from_rolled.translation.norm(), 1e-12);
      const Eigen::AngleAxisd aa(upright_from_rolled.rotation);
      EXPECT_NEAR(aa.angle() * 180.0 / kPi, std::abs(c.roll_deg), 1e-9);
      EXPECT_NEAR(std::abs(aa.axis().z()), 1.0, 1e-9);
      // Clockwise as seen by the viewer (image y down): the rolled x axis turns towards +y.
      const Eigen::Vector3d x_axis = upright_from_rolled.rotation * Eigen::Vector3d::UnitX();
      EXPECT_GT(x_axis.y() * c.roll_deg, 0.0) << c.rolled;
    }
  }
}

TEST(RenderPathsTest, PathsStartAtDifferentPoints) {
  const auto& all = Sequences();
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) {
      if (all[i].path == all[j].path) continue;
      EXPECT_GT((WorldFromCam(all[i], 0).translation - WorldFromCam(all[j], 0).translation).norm(),
                0.3);
    }
  }
}

TEST(RenderPathsTest, SceneAlwaysFillsTheImage) {
  const Scene scene = BuildScene(SceneOptions()).value();
  const common::PinholeCamera camera = DefaultCamera(160, 120);
  Rasteriser rasteriser(&scene, camera);
  for (const SequenceSpec& s : Sequences()) {
    for (double t = 0; t <= kFullDurationS; t += 10.0) {
      const RenderedFrame frame = rasteriser.Render(WorldFromCam(s, t));
      double min_depth, max_depth;
      cv::minMaxLoc(frame.depth_m, &min_depth, &max_depth);
      EXPECT_EQ(cv::countNonZero(frame.depth_m), camera.width * camera.height) << s.name << t;
      EXPECT_GT(min_depth, 0.25) << s.name << " t=" << t;
      EXPECT_LT(max_depth, 3.0) << s.name << " t=" << t;
    }
  }
}

}  // namespace
}  // namespace dslam::tools

namespace dslam::tools {
namespace {

double MaxTurnDegPerFrame(const SequenceSpec& s, double from_s, double to_s, double fps) {
  double max_deg = 0.0;
  for (double t = from_s; t + 1.0 / fps <= to_s; t += 1.0 / fps) {
    const Eigen::Quaterniond a = WorldFromCam(s, t).rotation, b = WorldFromCam(s, t + 1.0 / fps).rotation;
    max_deg = std::max(max_deg, a.angularDistance(b) * 180.0 / kPi);
  }
  return max_deg;
}

// The harder-motion sequences: the carriage's path with pans or shake on top, a smooth
// first second (so a monocular map can start), and the motion the names promise.
TEST(RenderPathsTest, MotionSequencesTurnAsDocumented) {
  const SequenceSpec pan = FindSequence("S01-A-PAN").value();
  const SequenceSpec hand = FindSequence("S01-B-HAND").value();
  EXPECT_LT(MaxTurnDegPerFrame(pan, 0.0, kPanStartS, 30.0), 1e-9);
  EXPECT_GE(MaxTurnDegPerFrame(pan, kPanStartS, kPanStartS + kPanDurationS, 30.0), 4.0);
  EXPECT_LT(MaxTurnDegPerFrame(pan, 0.0, 10.0, 30.0), 6.0);
  EXPECT_LT(MaxTurnDegPerFrame(hand, 0.0, 0.2, 30.0), 0.5);
  const double shake = MaxTurnDegPerFrame(hand, 1.0, 10.0, 30.0);
  EXPECT_GT(shake, 0.8);
  EXPECT_LT(shake, 3.0);
  for (const SequenceSpec* s : {&pan, &hand}) {
    const SequenceSpec& base = FindSequence(std::string("S01-") + s->path + "-0").value();
    for (double t = 0.0; t <= 10.0; t += 0.25) {
      // Same carriage path: the camera centre stays within the shake's few millimetres.
      EXPECT_LT((WorldFromCam(*s, t).translation - WorldFromCam(base, t).translation).norm(), 0.01)
          << s->name << " t=" << t;
    }
    // Pans come back: between bursts the view is the carriage's again.
    if (s == &pan) {
      EXPECT_LT(WorldFromCam(*s, kPanStartS + kPanDurationS + 0.1).rotation.angularDistance(
                    WorldFromCam(base, kPanStartS + kPanDurationS + 0.1).rotation),
                1e-9);
    }
  }
}

// Driving through a turn: the same small turn and step every frame, travelling along the
// camera's view (pitched down), above the table, with near table and far floor in view.
TEST(RenderPathsTest, DrivingTurnsAsDocumented) {
  const SequenceSpec drive = FindSequence("S01-D-TURN").value();
  constexpr double kFps = 30.0;
  const double turn_deg = kDriveSpeedMps / kDriveRadiusM / kFps * 180.0 / kPi;  // 0.61
  const double step_m = kDriveSpeedMps / kFps;
  for (double t = 0.0; t + 1.0 / kFps <= 10.0; t += 1.0 / kFps) {
    const common::Rigid3d a = WorldFromCam(drive, t), b = WorldFromCam(drive, t + 1.0 / kFps);
    EXPECT_NEAR(a.rotation.angularDistance(b.rotation) * 180.0 / kPi, turn_deg, 1e-6) << t;
    const Eigen::Vector3d step = b.translation - a.translation;
    EXPECT_NEAR(step.norm(), step_m, 1e-6) << t;
    // Along the view: the step lies in the camera's y-z plane, kDrivePitchDeg below its axis.
    const Eigen::Vector3d in_cam = a.rotation.inverse() * step.normalized();
    EXPECT_LT(std::abs(in_cam.x()), 0.01) << t;
    EXPECT_NEAR(std::atan2(-in_cam.y(), in_cam.z()) * 180.0 / kPi, kDrivePitchDeg, 0.5) << t;
    EXPECT_NEAR(a.translation.z(), kDriveHeightM, 1e-12);
  }
  // Near table, far floor: the view holds depths from under 0.6 m to over four times that.
  const Scene scene = BuildScene(SceneOptions()).value();
  const common::PinholeCamera camera = DefaultCamera(160, 120);
  Rasteriser rasteriser(&scene, camera);
  for (double t = 0.0; t <= 10.0; t += 2.5) {
    const RenderedFrame frame = rasteriser.Render(WorldFromCam(drive, t));
    double min_depth, max_depth;
    cv::minMaxLoc(frame.depth_m, &min_depth, &max_depth, nullptr, nullptr, frame.depth_m > 0);
    EXPECT_GT(cv::countNonZero(frame.depth_m), camera.width * camera.height / 2) << t;
    EXPECT_LT(min_depth, 0.6) << t;
    EXPECT_GT(max_depth, 4 * min_depth) << t;
  }
}

}  // namespace
}  // namespace dslam::tools
