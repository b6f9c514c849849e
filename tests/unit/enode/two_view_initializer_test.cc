// The two-view start refuses without parallax (static camera, pure rotation) and accepts a
// translating camera over a scene with depth variation, with the right motion direction.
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

}  // namespace
}  // namespace dslam::enode
