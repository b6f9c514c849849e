// The AR window's picture without a display: the keyframe's points and the cubes where their
// anchors put them (a keyframe still being mapped, or one the map has corrected), the text
// strip, and the points tracking's snapshot provides.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/image/image_pyramid.h"
#include "enode/ar/object_placement.h"
#include "enode/tracking/tracking_reference.h"
#include "enode/viewer/ar_view.h"
#include "support/plane_keyframe.h"

namespace dslam::enode {
namespace {

using common::Sim3d;

common::PinholeCamera Camera() { return testing::SmallCamera(); }

// Points of the plane z = 2 in keyframe coordinates, at every 2nd pixel.
std::shared_ptr<const std::vector<Eigen::Vector3d>> PlanePoints() {
  auto points = std::make_shared<std::vector<Eigen::Vector3d>>();
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2)
      points->push_back(Camera().Unproject(Eigen::Vector2d(x, y)) * 2.0);
  return points;
}

// A frame tracked against keyframe 1:1 (not finished: not in any map update yet).
ArLiveFrame Frame() {
  ArLiveFrame f;
  f.index = 17;
  f.grey = cv::Mat(240, 320, CV_8UC1, cv::Scalar(90));
  f.keyframe = {1, 1};
  f.map_from_kf = Sim3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0), 1.0);
  f.frame_from_kf =
      common::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d(0.01, 0.0, -0.05));
  f.points_in_kf = PlanePoints();
  return f;
}

common::VirtualObject PlaceOn(const ArLiveFrame& f, common::KeyframeId anchor,
                              const Sim3d& cam_from_kf, const Eigen::Vector2d& pixel,
                              uint32_t owner) {
  auto object = PlaceOnPoints(*f.points_in_kf, anchor, cam_from_kf, Camera(), pixel, {});
  CHECK(object.ok()) << object.message();
  object->owner = owner;
  object->id = (static_cast<uint64_t>(owner) << 32) | 0;
  object->rgba = 0xff000000u;  // red
  return *object;
}

std::shared_ptr<const MapUpdate> Update(
    std::vector<common::VirtualObject> objects,
    std::vector<std::pair<common::KeyframeId, Sim3d>> keyframes) {
  auto u = std::make_shared<MapUpdate>();
  u->node = 1;
  u->objects = std::move(objects);
  for (const auto& [id, pose] : keyframes) {
    auto kf = std::make_shared<common::Keyframe>();
    kf->id = id;
    u->keyframes.push_back({kf, pose, id.node});
  }
  return u;
}

bool IsRed(const cv::Vec3b& c) { return c[2] > 100 && c[0] < 60 && c[1] < 60; }

TEST(ArView, DrawsPointsAndACubeOnAKeyframeStillBeingMapped) {
  const ArLiveFrame f = Frame();
  const Eigen::Vector2d click(200, 150);
  const common::VirtualObject cube = PlaceOn(f, f.keyframe, Sim3d(f.frame_from_kf), click, 1);
  ArView view(Camera(), 1);
  view.SetMap(Update({cube}, {}));
  ArOverlay overlay;
  overlay.selected = cube.id;
  overlay.status = "hello";
  const ArPicture p = view.Draw(f, overlay);
  EXPECT_EQ(p.image_rows, 240);
  EXPECT_GT(p.bgr.rows, 240 + 2 * 18);  // help and status lines
  EXPECT_EQ(p.bgr.cols, 320);
  EXPECT_GT(p.points_drawn, 5000);
  EXPECT_LE(p.points_drawn, 12000);  // thinned: they would cover the image
  ASSERT_EQ(p.objects.size(), 1u);
  const ArObjectOnScreen& s = p.objects[0];
  EXPECT_EQ(s.object, cube.id);
  EXPECT_EQ(s.owner, 1u);
  EXPECT_LT(s.min_u, click.x());
  EXPECT_GT(s.max_u, click.x());
  EXPECT_LT(s.min_v, click.y());
  EXPECT_GT(s.max_v, click.y());
  // The cube's base sits on the clicked pixel; the cube rises towards the camera above it.
  EXPECT_TRUE(
      IsRed(p.bgr.at<cv::Vec3b>(static_cast<int>(click.y()) - 2, static_cast<int>(click.x()))));
  EXPECT_EQ(view.KeyframePose(f.keyframe)->translation, f.map_from_kf.translation);
  EXPECT_EQ(p.objects_not_anchored, 0);
}

TEST(ArView, CubesFollowTheirAnchorsPoseInTheMap) {
  const ArLiveFrame f = Frame();
  // A cube on keyframe 1:0 (in the map at the identity), placed from keyframe 1:1's view.
  const common::KeyframeId a{1, 0};
  const Sim3d map_from_a;
  const Sim3d a_from_kf = map_from_a.Inverse() * f.map_from_kf;
  const Sim3d cam_from_a = Sim3d(f.frame_from_kf) * a_from_kf.Inverse();
  common::VirtualObject cube = PlaceOn(f, a, cam_from_a, {160, 120}, 2);
  // Points of the plane seen from keyframe 1:1 are those of keyframe 1:0 moved: place again
  // on points expressed in 1:0's frame, so the cube really is on 1:0's surface.
  auto points_in_a = std::make_shared<std::vector<Eigen::Vector3d>>();
  for (const auto& p : *f.points_in_kf) points_in_a->push_back(a_from_kf * p);
  auto placed = PlaceOnPoints(*points_in_a, a, cam_from_a, Camera(), {160, 120}, {});
  ASSERT_TRUE(placed.ok());
  cube.anchor_from_object = placed->anchor_from_object;
  common::VirtualObject lost = cube;
  lost.id += 1;
  lost.anchor = {2, 9};  // a peer's keyframe that has not arrived
  ArView view(Camera(), 1);
  view.SetMap(Update({cube, lost}, {{a, map_from_a}}));
  const ArPicture before = view.Draw(f, {});
  ASSERT_EQ(before.objects.size(), 1u);
  EXPECT_EQ(before.objects_not_anchored, 1);
  EXPECT_NEAR(0.5 * (before.objects[0].min_u + before.objects[0].max_u), 160, 15);
  // The pose graph moves keyframe 1:0 by 5 cm along x: its cube moves right in the image.
  const Sim3d corrected(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.05, 0, 0), 1.0);
  view.SetMap(Update({cube, lost}, {{a, corrected}}));
  const ArPicture after = view.Draw(f, {});
  ASSERT_EQ(after.objects.size(), 1u);
  const double shift = after.objects[0].min_u - before.objects[0].min_u;
  EXPECT_NEAR(shift, 300 * 0.05 / 2.0, 2.0);  // fx * dx / depth
  // Once keyframe 1:1 is in the map, the map's pose for it is used.
  view.SetMap(Update({cube}, {{a, map_from_a}, {f.keyframe, f.map_from_kf * corrected}}));
  const ArPicture moved = view.Draw(f, {});
  ASSERT_EQ(moved.objects.size(), 1u);
  EXPECT_NEAR(moved.objects[0].min_u - before.objects[0].min_u, -300 * 0.05 / 2.0, 2.0);
}

TEST(ArView, HiddenPointsAndRemovedCubesAreNotDrawn) {
  const ArLiveFrame f = Frame();
  common::VirtualObject cube = PlaceOn(f, f.keyframe, Sim3d(f.frame_from_kf), {100, 100}, 1);
  cube.removed = true;
  ArView view(Camera(), 1);
  view.SetMap(Update({cube}, {}));
  ArOverlay overlay;
  overlay.show_points = false;
  const ArPicture p = view.Draw(f, overlay);
  EXPECT_EQ(p.points_drawn, 0);
  EXPECT_TRUE(p.objects.empty());
  cv::Mat image = p.bgr.rowRange(0, 240);
  cv::Mat grey;
  cv::extractChannel(image, grey, 2);
  EXPECT_EQ(cv::countNonZero(grey != 90), 0);  // the camera image only
  const ArPicture waiting = view.DrawWaiting("waiting", overlay);
  EXPECT_EQ(waiting.bgr.rows, p.bgr.rows);  // same window size before and after tracking starts
}

TEST(ArView, TextWrapsAtSeparators) {
  const auto one = WrapText("a | b | c", 1000, 0.45);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], "a | b | c");
  const auto three = WrapText("first part | second part | third part", 90, 0.45);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[1], "second part");
}

// What the app hands the window: tracking's snapshot of the keyframe, as points.
TEST(ArView, ReferencePointsAreTheKeyframesDepthInItsFrame) {
  const common::PinholeCamera camera = Camera();
  cv::Mat grey(240, 320, CV_8UC1);
  cv::randu(grey, 0, 255);
  std::vector<float> d(320 * 240, 0.f), v(d.size(), 1e-4f);
  for (int y = 10; y < 230; y += 3)
    for (int x = 10; x < 310; x += 3) d[y * 320 + x] = 0.5f + 0.001f * x;
  const size_t with_depth = std::count_if(d.begin(), d.end(), [](float x) { return x > 0; });
  const common::ImagePyramid pyramid(grey, 3);
  // Tracking thins its finest level to 500 points; the window still gets every one.
  const TrackingReferencePtr ref =
      BuildTrackingReference({1, 4}, Sim3d(), camera, pyramid, d, v, 500);
  EXPECT_LE(ref->levels[0].size(), 500u);
  const std::vector<Eigen::Vector3d> points = ReferencePoints(*ref);
  ASSERT_EQ(points.size(), with_depth);
  ASSERT_GT(points.size(), 5000u);
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector2d uv = camera.Project(p);
    const int x = static_cast<int>(std::lround(uv.x())), y = static_cast<int>(std::lround(uv.y()));
    ASSERT_NEAR(uv.x(), x, 1e-3);
    ASSERT_NEAR(1.0 / p.z(), d[y * 320 + x], 1e-5);
  }
}

}  // namespace
}  // namespace dslam::enode
