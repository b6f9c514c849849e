#include <gtest/gtest.h>

#include "enode/ar/ar_renderer.h"
#include "enode/ar/ar_script.h"
#include "enode/ar/object_placement.h"

namespace dslam::enode {
namespace {

using common::Sim3d;

common::PinholeCamera Camera() {
  common::PinholeCamera c;
  c.width = 320;
  c.height = 240;
  c.fx = c.fy = 300;
  c.cx = 159.5;
  c.cy = 119.5;
  return c;
}

// A keyframe looking at the plane z = 2 (keyframe coordinates), depth at every 2nd pixel,
// posed in the map by a known similarity.
common::Keyframe PlaneKeyframe() {
  common::Keyframe kf;
  kf.id = {1, 7};
  kf.camera = Camera();
  kf.map_from_kf = Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())),
                         Eigen::Vector3d(0.5, -0.2, 1.0), 1.7);
  kf.inv_depth = cv::Mat::zeros(240, 320, CV_32FC1);
  kf.variance = cv::Mat::zeros(240, 320, CV_32FC1);
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2) {
      kf.inv_depth.at<float>(y, x) = 0.5f;
      kf.variance.at<float>(y, x) = 1e-4f;
    }
  return kf;
}

TEST(ObjectPlacement, SitsOnThePlaneUnderThePixelFacingTheCamera) {
  const common::Keyframe kf = PlaneKeyframe();
  // Current view: slightly moved from the keyframe.
  const Sim3d kf_from_cam(Eigen::Quaterniond(Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX())),
                          Eigen::Vector3d(0.1, 0.05, -0.2), 1.0);
  const Sim3d cam_from_map = (kf.map_from_kf * kf_from_cam).Inverse();
  const Eigen::Vector2d click(200.0, 90.0);
  auto obj = PlaceOnSurface(kf, cam_from_map, Camera(), click, {});
  ASSERT_TRUE(obj.ok()) << obj.message();
  EXPECT_EQ(obj->anchor, kf.id);
  // On the plane z = 2 of the keyframe, normal towards the camera (-z).
  EXPECT_NEAR(obj->anchor_from_object.translation.z(), 2.0, 1e-6);
  const Eigen::Vector3d normal = obj->anchor_from_object.rotation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(normal.z(), -1.0, 1e-6);
  // Its origin projects back onto the clicked pixel.
  PlacedObject placed{*obj, kf.map_from_kf * obj->anchor_from_object};
  auto px = ProjectObjectOrigin(Camera(), cam_from_map, placed);
  ASSERT_TRUE(px.has_value());
  EXPECT_LT((*px - click).norm(), 1e-6);
  EXPECT_NEAR(obj->size, 0.15 * obj->anchor_from_object.translation.norm(), 1e-9);
}

TEST(ObjectPlacement, RefusesWhereThereIsNoDepth) {
  common::Keyframe kf = PlaneKeyframe();
  kf.inv_depth.setTo(0);
  auto obj = PlaceOnSurface(kf, kf.map_from_kf.Inverse(), Camera(), {100, 100}, {});
  EXPECT_FALSE(obj.ok());
}

TEST(ArRenderer, DrawsTheCubeWhereItProjects) {
  const common::Keyframe kf = PlaneKeyframe();
  const Sim3d cam_from_map = kf.map_from_kf.Inverse();
  auto obj = PlaceOnSurface(kf, cam_from_map, Camera(), {160, 120}, {});
  ASSERT_TRUE(obj.ok());
  obj->rgba = 0xff000000u;  // pure red
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  RenderObjects(img, Camera(), cam_from_map, {{*obj, kf.map_from_kf * obj->anchor_from_object}});
  const cv::Vec3b centre = img.at<cv::Vec3b>(120, 160);
  EXPECT_GT(centre[2], 100);  // red channel
  EXPECT_LT(centre[0], 30);
  EXPECT_EQ(img.at<cv::Vec3b>(5, 5), cv::Vec3b(0, 0, 0));  // far from the cube: untouched
  // Behind the camera: nothing drawn.
  cv::Mat img2(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  const Sim3d flipped(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d::Zero(), 1.0);
  RenderObjects(img2, Camera(), flipped * cam_from_map,
                {{*obj, kf.map_from_kf * obj->anchor_from_object}});
  EXPECT_EQ(cv::countNonZero(img2.reshape(1)), 0);
}

TEST(ArScript, ParsesAndReportsErrors) {
  auto s = ParseArScript("# demo\nplace 2.0 320 240 0.1\nplace 0.5 10 20\nremove 3 0\n");
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(s->size(), 3u);
  EXPECT_DOUBLE_EQ((*s)[0].time_s, 0.5);  // sorted by time
  EXPECT_FALSE((*s)[0].size_rel.has_value());
  EXPECT_DOUBLE_EQ(*(*s)[1].size_rel, 0.1);
  EXPECT_EQ((*s)[2].kind, ArCommand::Kind::kRemove);
  auto bad = ParseArScript("place 1 2\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("line 1"), std::string::npos);
  EXPECT_FALSE(ParseArScript("jump 1 2 3\n").ok());
  EXPECT_FALSE(ParseArScript("place 1 2 3 -1\n").ok());
}

}  // namespace
}  // namespace dslam::enode
