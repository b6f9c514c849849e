// The two-view start refuses without parallax (static camera, pure rotation) and accepts a
// translating camera over a scene with depth variation, with the right motion direction. A
// reference whose corners leave the view before the parallax needed starts from its best
// view instead of starting over.
#include <gtest/gtest.h>

#include "common/geometry/sim3.h"
#include "enode/tracking/two_view_initializer.h"
#include "textured_plane.h"

namespace dslam::enode {
namespace {

using common::Rigid3d;

TEST(TwoViewInitializerTest, StaticCameraNeverInitialises) {
  const common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane(Eigen::Vector3d(0, 0, 1), 2.0);
  const cv::Mat img = plane.Render(cam, Rigid3d());
  TwoViewInitializer init(cam, InitializerOptions{});
  for (int i = 0; i < 30; ++i) EXPECT_FALSE(init.AddFrame(i, img).has_value()) << i;
  EXPECT_NE(init.last_reason().find("flow"), std::string::npos) << init.last_reason();
}

TEST(TwoViewInitializerTest, PureRotationNeverInitialises) {
  const common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane(Eigen::Vector3d(0, 0, 1), 2.0);
  TwoViewInitializer init(cam, InitializerOptions{});
  for (int i = 0; i < 25; ++i) {
    const Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.004 * i, Eigen::Vector3d::UnitY())),
                       Eigen::Vector3d::Zero());
    EXPECT_FALSE(init.AddFrame(i, plane.Render(cam, pose)).has_value()) << i;
  }
  EXPECT_LT(init.best_parallax_deg(), InitializerOptions{}.min_parallax_deg);
}

TEST(TwoViewInitializerTest, SidewaysMotionInitialisesWithRightDirection) {
  const common::PinholeCamera cam = testing::TexturedPlane::Camera();
  // A steeply slanted plane gives depths from about 1 to 3 units.
  testing::TexturedPlane plane(Eigen::Vector3d(0.0, 0.7, 1.0), 1.6);
  TwoViewInitializer init(cam, InitializerOptions{});
  std::optional<TwoViewResult> res;
  Rigid3d pose;
  for (int i = 0; i < 40 && !res; ++i) {
    pose = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.02 * i, 0.0, 0.0));
    res = init.AddFrame(i, plane.Render(cam, pose));
  }
  ASSERT_TRUE(res.has_value()) << init.last_reason();
  EXPECT_GE(res->median_parallax_deg, InitializerOptions{}.min_parallax_deg);
  // second_from_reference translation is -(camera motion) in this set-up.
  const Eigen::Vector3d expected = -pose.translation.normalized();
  EXPECT_GT(res->second_from_reference.translation.normalized().dot(expected), 0.995);
  EXPECT_LT(common::RotationAngle(res->second_from_reference.rotation) * 180 / M_PI, 0.5);
  EXPECT_GT(static_cast<int>(res->seeds.size()), InitializerOptions{}.min_inliers);
}

// A camera moving sideways by 10 cm a frame over the slanted plane (depths 1-3): its
// corners leave the view within 20 frames, with the parallax needed out of reach (60 deg);
// `last_chance_deg` decides what happens then.
struct LeavingRun {
  std::optional<TwoViewResult> res;
  int returned_at = -1;  // frame whose AddFrame returned the start
  Rigid3d pose_of_second;
};

LeavingRun RunLeavingCamera(double last_chance_deg) {
  const common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane(Eigen::Vector3d(0.0, 0.7, 1.0), 1.6);
  InitializerOptions o;
  o.min_parallax_deg = 60.0;
  o.fallback_parallax_deg = 60.0;
  o.last_chance_parallax_deg = last_chance_deg;
  TwoViewInitializer init(cam, o);
  LeavingRun run;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 30 && !run.res; ++i) {
    poses.emplace_back(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0.0, 0.0));
    run.res = init.AddFrame(i, plane.Render(cam, poses.back()));
    if (run.res) run.returned_at = i;
  }
  if (run.res) run.pose_of_second = poses.at(run.res->second_id);
  return run;
}

TEST(TwoViewInitializerTest, CornersLostBeforeTheParallaxStartFromTheBestView) {
  const LeavingRun run = RunLeavingCamera(1.0);
  ASSERT_TRUE(run.res.has_value());
  // An earlier frame than the one that lost the corners, on the same reference.
  EXPECT_EQ(run.res->reference_id, 0);
  EXPECT_LT(run.res->second_id, run.returned_at);
  EXPECT_GE(run.res->median_parallax_deg, 1.0);
  // The view is the last before the corners left (frame 22 of 24, 46 deg, 81 seeds): the
  // corners have drifted over 22 frames, so the rotation is held to 1 deg, not the 0.5 deg
  // of the short start above.
  const Eigen::Vector3d expected = -run.pose_of_second.translation.normalized();
  EXPECT_GT(run.res->second_from_reference.translation.normalized().dot(expected), 0.995);
  EXPECT_LT(common::RotationAngle(run.res->second_from_reference.rotation) * 180 / M_PI, 1.0);
  EXPECT_GT(static_cast<int>(run.res->seeds.size()), InitializerOptions{}.min_inliers);
}

TEST(TwoViewInitializerTest, WithoutALastChanceTheLeavingReferenceIsGivenUp) {
  // The counterfactual of the test above: no view is good enough, so no start.
  EXPECT_FALSE(RunLeavingCamera(90.0).res.has_value());
}

}  // namespace
}  // namespace dslam::enode
