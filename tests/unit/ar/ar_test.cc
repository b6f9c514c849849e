#include <gtest/gtest.h>

#include "enode/ar/ar_interaction.h"
#include "enode/ar/ar_renderer.h"
#include "enode/ar/ar_script.h"
#include "enode/ar/object_placement.h"
#include "support/plane_keyframe.h"

namespace dslam::enode {
namespace {

using common::Sim3d;

common::PinholeCamera Camera() { return testing::SmallCamera(); }

// A keyframe looking at the plane z = 2 (keyframe coordinates), depth at every 2nd pixel,
// posed in the map by a known similarity.
common::Keyframe PlaneKeyframe() {
  return testing::PlaneKeyframe(
      {1, 7}, Sim3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())),
                    Eigen::Vector3d(0.5, -0.2, 1.0), 1.7),
      0.0);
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

// The AR window places on points in keyframe coordinates: the same object as the keyframe's
// own depth gives (what scripted placement uses).
TEST(ObjectPlacement, OnPointsIsPlacementOnTheKeyframesDepth) {
  const common::Keyframe kf = PlaneKeyframe();
  std::vector<Eigen::Vector3d> points;
  for (int y = 0; y < kf.inv_depth.rows; ++y)
    for (int x = 0; x < kf.inv_depth.cols; ++x)
      if (const float d = kf.inv_depth.at<float>(y, x); d > 0)
        points.push_back(kf.camera.Unproject(Eigen::Vector2d(x, y)) / d);
  const Sim3d kf_from_cam(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())),
                          Eigen::Vector3d(-0.1, 0.02, 0.1), 1.0);
  const Sim3d cam_from_map = (kf.map_from_kf * kf_from_cam).Inverse();
  const Eigen::Vector2d click(120.0, 150.0);
  auto a = PlaceOnSurface(kf, cam_from_map, Camera(), click, {}, 0.2);
  auto b = PlaceOnPoints(points, kf.id, kf_from_cam.Inverse(), Camera(), click, {}, 0.2);
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(b.ok()) << b.message();
  EXPECT_EQ(b->anchor, kf.id);
  EXPECT_LT((a->anchor_from_object.translation - b->anchor_from_object.translation).norm(), 1e-9);
  EXPECT_LT(a->anchor_from_object.rotation.angularDistance(b->anchor_from_object.rotation), 1e-9);
  EXPECT_NEAR(a->size, b->size, 1e-12);
  EXPECT_FALSE(PlaceOnPoints({}, kf.id, kf_from_cam.Inverse(), Camera(), click, {}).ok());
}

// A click beside an object's edge: the object's face (7.5 % nearer, within the 12 px around
// the pixel) must not tilt the surface or move the anchor off the plane the pixel is on.
TEST(ObjectPlacement, BesideAnEdgeSitsOnTheSurfaceUnderThePixel) {
  common::Keyframe kf = PlaneKeyframe();
  const Eigen::Vector2d click(200.0, 90.0);
  for (int y = 0; y < kf.inv_depth.rows; ++y)
    for (int x = 205; x < kf.inv_depth.cols; ++x)
      if (float& d = kf.inv_depth.at<float>(y, x); d > 0) d = static_cast<float>(1.0 / 1.85);
  auto obj = PlaceOnSurface(kf, kf.map_from_kf.Inverse(), Camera(), click, {});
  ASSERT_TRUE(obj.ok()) << obj.message();
  EXPECT_NEAR(obj->anchor_from_object.translation.z(), 2.0, 1e-6);
  const Eigen::Vector3d normal = obj->anchor_from_object.rotation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(normal.z(), -1.0, 1e-6);
  // On the face itself (the click moved onto it): the face.
  auto on_face = PlaceOnSurface(kf, kf.map_from_kf.Inverse(), Camera(), {210.0, 90.0}, {});
  ASSERT_TRUE(on_face.ok()) << on_face.message();
  EXPECT_NEAR(on_face->anchor_from_object.translation.z(), 1.85, 1e-6);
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

common::VirtualObject Cube(uint32_t owner, uint32_t counter, bool removed = false) {
  common::VirtualObject o;
  o.owner = owner;
  o.id = (static_cast<uint64_t>(owner) << 32) | counter;
  o.removed = removed;
  return o;
}

ArObjectOnScreen OnScreen(const common::VirtualObject& o, double u, double v, double depth) {
  ArObjectOnScreen s;
  s.object = o.id;
  s.owner = o.owner;
  s.min_u = u - 10;
  s.max_u = u + 10;
  s.min_v = v - 10;
  s.max_v = v + 10;
  s.depth = depth;
  return s;
}

template <typename T>
const T& As(const std::optional<ArRequest>& r) {
  EXPECT_TRUE(r.has_value());
  EXPECT_TRUE(r && std::holds_alternative<T>(*r));
  static const T kNone{};
  return r && std::holds_alternative<T>(*r) ? std::get<T>(*r) : kNone;
}

TEST(ArInteraction, AClickOnEmptySpaceAsksToPlaceThere) {
  ArInteraction ui(2);
  EXPECT_FALSE(ui.selected().has_value());
  const auto r = ui.OnClick({123, 45}, {});
  EXPECT_EQ(As<ArPlaceRequest>(r).pixel, Eigen::Vector2d(123, 45));
  // A peer's cube is not selectable: a click on it places on the surface there.
  const common::VirtualObject peer = Cube(1, 0);
  ui.OnObjects({peer});
  EXPECT_EQ(As<ArPlaceRequest>(ui.OnClick({100, 100}, {OnScreen(peer, 100, 100, 1)})).pixel,
            Eigen::Vector2d(100, 100));
  EXPECT_FALSE(ui.selected().has_value());
}

TEST(ArInteraction, KeysActOnTheNewestOwnCubeUnlessAnotherWasPicked) {
  ArInteraction ui(2);
  // Nothing to act on yet.
  EXPECT_FALSE(ui.OnKey('d').has_value());
  EXPECT_FALSE(ui.OnKey('+').has_value());
  const common::VirtualObject a = Cube(2, 0), b = Cube(2, 1), peer = Cube(1, 0);
  ui.OnObjects({a, peer, b});
  EXPECT_EQ(ui.own_objects(), 2);
  EXPECT_EQ(*ui.selected(), b.id);
  EXPECT_EQ(As<ArResizeRequest>(ui.OnKey('+')).factor, 1.25);
  EXPECT_EQ(As<ArResizeRequest>(ui.OnKey('=')).object, b.id);
  EXPECT_EQ(As<ArResizeRequest>(ui.OnKey(ar_keys::kKeypadPlus)).factor, 1.25);
  EXPECT_DOUBLE_EQ(As<ArResizeRequest>(ui.OnKey('-')).factor, 0.8);
  EXPECT_DOUBLE_EQ(As<ArResizeRequest>(ui.OnKey(ar_keys::kKeypadMinus)).factor, 0.8);
  // A click on the older cube (the front one where two overlap) picks it.
  EXPECT_FALSE(ui.OnClick({52, 48}, {OnScreen(b, 55, 50, 2.0), OnScreen(a, 50, 50, 1.0)}).has_value());
  EXPECT_EQ(*ui.selected(), a.id);
  EXPECT_EQ(As<ArRemoveRequest>(ui.OnKey('d')).object, a.id);
  // Removed: gone from the selection at once, even if a stale update still lists it.
  ui.OnObjects({a, peer, b});
  EXPECT_EQ(*ui.selected(), b.id);
  EXPECT_EQ(ui.own_objects(), 1);
  EXPECT_EQ(As<ArRemoveRequest>(ui.OnKey(ar_keys::kDelete)).object, b.id);
  EXPECT_FALSE(ui.selected().has_value());
  EXPECT_FALSE(ui.OnKey(ar_keys::kAsciiDelete).has_value());
}

TEST(ArInteraction, TabCyclesThroughOwnCubesAndPlacementSelects) {
  ArInteraction ui(4);
  const common::VirtualObject a = Cube(4, 0), b = Cube(4, 1), gone = Cube(4, 2, true);
  ui.OnObjects({a, b, gone});
  EXPECT_EQ(*ui.selected(), b.id);
  EXPECT_FALSE(ui.OnKey(ar_keys::kTab).has_value());
  EXPECT_EQ(*ui.selected(), a.id);
  ui.OnKey(ar_keys::kTab);
  EXPECT_EQ(*ui.selected(), b.id);
  // The hub's answer may come before the map update that lists the new cube.
  const common::VirtualObject c = Cube(4, 3);
  ui.OnPlaced(c.id);
  EXPECT_EQ(*ui.selected(), c.id);
  ui.OnObjects({a, b, c});
  EXPECT_EQ(*ui.selected(), c.id);
  EXPECT_EQ(ui.own_objects(), 3);
}

TEST(ArInteraction, PointsToggleAndClose) {
  ArInteraction ui(1);
  EXPECT_TRUE(ui.show_points());
  ui.OnKey('h');
  EXPECT_FALSE(ui.show_points());
  ui.OnKey('H');
  EXPECT_TRUE(ui.show_points());
  EXPECT_FALSE(ui.OnKey(-1).has_value());
  EXPECT_FALSE(ui.close_requested());
  ui.OnKey(ar_keys::kEscape);
  EXPECT_TRUE(ui.close_requested());
  ArInteraction other(1);
  other.OnKey('q');
  EXPECT_TRUE(other.close_requested());
  EXPECT_NE(ArInteraction::HelpLine().find("d/Del"), std::string::npos);
  EXPECT_EQ(ObjectName((uint64_t{7} << 32) | 12), "7:12");
}

}  // namespace
}  // namespace dslam::enode
