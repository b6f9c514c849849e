// The frame trajectory written to frames.tum: frames follow their keyframe's final pose and
// share the correction the optimisation made up to the next keyframe.
#include <gtest/gtest.h>

#include "enode/pipeline/outputs.h"

namespace dslam::enode {
namespace {

using common::KeyframeId;
using common::Rigid3d;
using common::Sim3d;

Rigid3d Pose(double yaw, double x, double y, double z) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())),
                 Eigen::Vector3d(x, y, z));
}

double PositionError(const Sim3d& a, const Sim3d& b) { return (a.translation - b.translation).norm(); }
double AngleError(const Sim3d& a, const Sim3d& b) { return a.rotation.angularDistance(b.rotation); }

// Keyframe A at t = 0 (index 0) and B at t = 1 (index 10), made from frame 10 tracked
// against A; frames 0..12 tracked against A on a straight path, 11 and 12 after B's frame.
// The optimisation moved B away from frame 10's tracked pose.
struct TwoKeyframes {
  RunSnapshot snapshot;
  KeyframeId a{1, 0}, b{1, 1};
  Sim3d world_from_a = Sim3d(Pose(0.1, 1, 2, 3));
  Sim3d world_from_b;
  Rigid3d a_from_frame(int i) const { return Pose(0.01 * i, 0.1 * i, 0, 0.02 * i); }
  TwoKeyframes() {
    // B's optimised pose: frame 10's tracked pose corrected by 5 cm and 2 deg; B's depth
    // units are half of A's (scale 2).
    const Sim3d tracked_b = world_from_a * Sim3d(a_from_frame(10));
    const Sim3d corrected = Sim3d(Pose(0.035, 0.05, -0.02, 0.01)) * tracked_b;
    world_from_b = Sim3d(corrected.rotation, corrected.translation, 2.0);
    for (const auto& [id, t] : {std::pair{a, 0.0}, std::pair{b, 1.0}}) {
      auto kf = std::make_shared<common::Keyframe>();
      kf->id = id;
      kf->timestamp_s = t;
      snapshot.keyframes.push_back(kf);
    }
    snapshot.world_from_kf[a] = world_from_a;
    snapshot.world_from_kf[b] = world_from_b;
    for (int i = 0; i <= 12; ++i)
      snapshot.frames.push_back({i, 0.1 * i, a, a_from_frame(i).Inverse()});
  }
};

TEST(FramePoses, TheFrameThatMadeAKeyframeHasItsPose) {
  TwoKeyframes s;
  const auto poses = FramePoses(s.snapshot);
  ASSERT_EQ(poses.size(), 13u);
  EXPECT_LT(PositionError(poses.at(10), s.world_from_b), 1e-9);
  EXPECT_LT(AngleError(poses.at(10), s.world_from_b), 1e-9);
  // The keyframe's own frame is the keyframe's pose.
  EXPECT_LT(PositionError(poses.at(0), s.world_from_a), 1e-9);
}

TEST(FramePoses, FramesBetweenShareTheCorrectionLinearly) {
  TwoKeyframes s;
  const auto poses = FramePoses(s.snapshot);
  const Sim3d tracked5 = s.world_from_a * Sim3d(s.a_from_frame(5));
  const Sim3d tracked10 = s.world_from_a * Sim3d(s.a_from_frame(10));
  // Half-way: about half the correction (5 cm and 2 deg at B).
  const double full = PositionError(tracked10, s.world_from_b);
  const double half = PositionError(tracked5, poses.at(5));
  EXPECT_GT(half, 0.3 * full);
  EXPECT_LT(half, 0.7 * full);
  EXPECT_NEAR(AngleError(tracked5, poses.at(5)), 0.5 * AngleError(tracked10, s.world_from_b), 1e-6);
  // Corrections grow monotonically along the segment.
  double last = -1.0;
  for (int i = 0; i <= 10; ++i) {
    const double c = AngleError(s.world_from_a * Sim3d(s.a_from_frame(i)), poses.at(i));
    EXPECT_GE(c, last - 1e-12) << "frame " << i;
    last = c;
  }
}

TEST(FramePoses, FramesAfterTheNextKeyframeTakeTheWholeCorrection) {
  TwoKeyframes s;
  const auto poses = FramePoses(s.snapshot);
  // Frame 12 relative to B is what tracking measured relative to frame 10.
  const Rigid3d ten_from_twelve = s.a_from_frame(10).Inverse() * s.a_from_frame(12);
  const Sim3d expected_rigid =
      Sim3d(Rigid3d(s.world_from_b.rotation, s.world_from_b.translation) * ten_from_twelve);
  EXPECT_LT(AngleError(poses.at(12), expected_rigid), 1e-9);
}

TEST(FramePoses, WithoutASuccessorFramesFollowTheirKeyframe) {
  TwoKeyframes s;
  s.snapshot.frames.erase(s.snapshot.frames.begin() + 10);  // no frame made B
  const auto poses = FramePoses(s.snapshot);
  for (const auto& [i, pose] : poses) {
    const Sim3d expected = s.world_from_a * Sim3d(s.a_from_frame(i));
    EXPECT_LT(PositionError(pose, expected), 1e-9) << "frame " << i;
  }
}

}  // namespace
}  // namespace dslam::enode
