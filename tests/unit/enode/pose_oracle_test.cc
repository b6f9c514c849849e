#include "enode/pipeline/pose_oracle.h"

#include <cmath>

#include <gtest/gtest.h>

namespace dslam::enode {
namespace {

common::Rigid3d Pose(double yaw, const Eigen::Vector3d& t) {
  return common::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())), t);
}

// Two true poses (keyframe at t = 1, frame at t = 2, given out of order) and a tracked
// frame_from_kf with its own rotation and translation, in other units than the truth's.
class PoseOracleTest : public ::testing::Test {
 protected:
  const common::Rigid3d world_from_kf = Pose(0.1, {1.0, 0.0, 2.0});
  const common::Rigid3d world_from_frame = Pose(0.3, {1.5, 0.2, 3.0});
  const common::Rigid3d truth = world_from_frame.Inverse() * world_from_kf;
  const common::Rigid3d tracked = Pose(-0.18, {0.4, -0.1, -0.9});
  common::Trajectory Truth() const { return {{2.0, world_from_frame}, {1.0, world_from_kf}}; }
};

TEST_F(PoseOracleTest, RotationTakesTheTrueRotationAndKeepsTrackingsTranslation) {
  const PoseOracle oracle(Truth(), OracleParts::kRotation);
  const common::Rigid3d out = oracle.Apply(2.0, 1.0, tracked);
  EXPECT_LT(out.rotation.angularDistance(truth.rotation), 1e-12);
  EXPECT_LT((out.translation - tracked.translation).norm(), 1e-12);
}

TEST_F(PoseOracleTest, DirectionTakesTheTrueDirectionAtTrackingsLength) {
  const PoseOracle oracle(Truth(), OracleParts::kDirection);
  const common::Rigid3d out = oracle.Apply(2.0, 1.0, tracked);
  EXPECT_LT(out.rotation.angularDistance(tracked.rotation), 1e-12);
  EXPECT_NEAR(out.translation.norm(), tracked.translation.norm(), 1e-12);
  EXPECT_LT((out.translation.normalized() - truth.translation.normalized()).norm(), 1e-12);
}

TEST_F(PoseOracleTest, BothTakesRotationAndDirection) {
  const PoseOracle oracle(Truth(), OracleParts::kBoth);
  const common::Rigid3d out = oracle.Apply(2.0004, 0.9996, tracked);  // within 1 ms
  EXPECT_LT(out.rotation.angularDistance(truth.rotation), 1e-12);
  EXPECT_NEAR(out.translation.norm(), tracked.translation.norm(), 1e-12);
  EXPECT_LT((out.translation.normalized() - truth.translation.normalized()).norm(), 1e-12);
}

TEST_F(PoseOracleTest, AFrameWithoutATruePoseKeepsTrackingsPose) {
  const PoseOracle oracle(Truth(), OracleParts::kBoth);
  for (const auto& [frame, kf] : {std::pair{2.01, 1.0}, {2.0, 0.5}, {3.0, 1.0}}) {
    const common::Rigid3d out = oracle.Apply(frame, kf, tracked);
    EXPECT_LT(out.rotation.angularDistance(tracked.rotation), 1e-15) << frame << " " << kf;
    EXPECT_LT((out.translation - tracked.translation).norm(), 1e-15) << frame << " " << kf;
  }
}

TEST_F(PoseOracleTest, RotationIsTheTrueFrameFromKeyframeRotationWhenBothArePosed) {
  const PoseOracle oracle(Truth(), OracleParts::kDirection);  // whatever the parts
  const std::optional<Eigen::Quaterniond> r = oracle.Rotation(2.0, 1.0);
  ASSERT_TRUE(r.has_value());
  EXPECT_LT(r->angularDistance(truth.rotation), 1e-12);
  EXPECT_FALSE(oracle.Rotation(2.0, 0.5).has_value());
  EXPECT_FALSE(oracle.Rotation(3.0, 1.0).has_value());
}

TEST(PoseOracleParts, ParsesTheThreeNamesAndRefusesOthers) {
  EXPECT_EQ(*ParseOracleParts("rotation"), OracleParts::kRotation);
  EXPECT_EQ(*ParseOracleParts("direction"), OracleParts::kDirection);
  EXPECT_EQ(*ParseOracleParts("both"), OracleParts::kBoth);
  EXPECT_FALSE(ParseOracleParts("translation").ok());
  EXPECT_FALSE(ParseOracleParts("").ok());
}

}  // namespace
}  // namespace dslam::enode
