// The AR window for real: a highgui window on an X display (ctest runs this binary under
// xvfb-run as ar_window_test_xvfb), a rendered keyframe with exact depth as the tracked
// keyframe, a second rendered view as the tracked frame, and a collaboration thread (a
// standalone CollabHub) that carries out the edits. Mouse clicks and key presses go in
// through the X server (XTest), so they take the path a user's do; the test reads back what
// the window shows, from the window and from the screen. Skipped, with a message, without a
// display.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <mutex>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>

#include "common/image/image_pyramid.h"
#include "enode/collab/collab_hub.h"
#include "enode/tracking/tracking_reference.h"
#include "enode/viewer/ar_window.h"
#include "render/paths.h"
#include "support/rendered_keyframe.h"
#include "x_session.h"

namespace dslam::enode {
namespace {

using common::Rigid3d;
using common::Sim3d;
using Clock = std::chrono::steady_clock;

constexpr uint32_t kNode = 3;  // odd: orange cubes
constexpr const char* kTitle = "dslam AR window test";

// Pixels of the cube's colour (orange, shaded) in the camera image part of a picture (the
// text strip below has coloured text); the camera image is grey, the points green, the
// selection frame yellow-orange.
int CountOrange(const cv::Mat& picture) {
  const cv::Mat bgr = picture.rowRange(0, std::min(picture.rows, 480));
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      const int b = c[0], g = c[1], r = c[2];
      if (r > b + 60 && g > b + 20 && r > g + 20) ++n;
    }
  return n;
}

int CountGreen(const cv::Mat& bgr) {
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      if (c[1] > 200 && c[0] < 80 && c[2] < 80) ++n;
    }
  return n;
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return 1e9;
  cv::Mat d;
  cv::absdiff(a, b, d);
  const cv::Scalar m = cv::mean(d);
  return (m[0] + m[1] + m[2]) / 3.0;
}

// The tracked frame and its keyframe, rendered with exact depth.
struct TestScene {
  common::PinholeCamera camera;
  common::Keyframe keyframe;
  cv::Mat frame_grey;
  cv::Mat frame_depth_m;
  Rigid3d frame_from_kf;
  ArLiveFrame live;
};

TestScene MakeScene() {
  TestScene s;
  s.camera = tools::DefaultCamera(640, 480);
  auto scene = tools::BuildScene({});
  CHECK(scene.ok()) << scene.message();
  auto spec = tools::FindSequence("S01-A-0");
  CHECK(spec.ok());
  tools::Rasteriser rasteriser(&*scene, s.camera);
  const Rigid3d world_from_kf = tools::WorldFromCam(*spec, 2.0);
  const Rigid3d world_from_frame = tools::WorldFromCam(*spec, 2.3);
  s.keyframe = testing::RenderedKeyframe(rasteriser, s.camera, world_from_kf, {kNode, 5});
  const tools::RenderedFrame frame = rasteriser.Render(world_from_frame);
  frame.intensity.convertTo(s.frame_grey, CV_8U, 255.0);
  s.frame_depth_m = frame.depth_m;
  s.frame_from_kf = world_from_frame.Inverse() * world_from_kf;
  // What the app hands the window: tracking's snapshot of the keyframe, as points.
  std::vector<float> d(s.keyframe.inv_depth.begin<float>(), s.keyframe.inv_depth.end<float>());
  std::vector<float> v(s.keyframe.variance.begin<float>(), s.keyframe.variance.end<float>());
  const common::ImagePyramid pyramid(s.keyframe.image, 5);
  const TrackingReferencePtr ref =
      BuildTrackingReference(s.keyframe.id, s.keyframe.map_from_kf, s.camera, pyramid, d, v, 8000);
  s.live.index = 42;
  s.live.grey = s.frame_grey;
  s.live.keyframe = s.keyframe.id;
  s.live.map_from_kf = s.keyframe.map_from_kf;
  s.live.frame_from_kf = s.frame_from_kf;
  s.live.points_in_kf = std::make_shared<const std::vector<Eigen::Vector3d>>(ReferencePoints(*ref));
  return s;
}

// A pixel of the frame on a flat patch (exact depth planar to 0.2 mm over 31 x 31 pixels),
// at least `min_distance` px from `avoid`; the patch's point under it and its normal, in
// the frame's coordinates.
struct Target {
  Eigen::Vector2d pixel;
  Eigen::Vector3d point_in_frame;
  Eigen::Vector3d normal_in_frame;
};

std::optional<Target> FlatTarget(const TestScene& s, const std::vector<Eigen::Vector2d>& avoid,
                                 double min_distance) {
  for (int radius = 0; radius < 200; radius += 20)
    for (int dy = -radius; dy <= radius; dy += 20)
      for (int dx = -radius; dx <= radius; dx += 20) {
        if (std::max(std::abs(dx), std::abs(dy)) != radius) continue;
        const int u = 320 + dx, v = 240 + dy;
        bool far = true;
        for (const auto& a : avoid) far = far && (a - Eigen::Vector2d(u, v)).norm() >= min_distance;
        if (!far) continue;
        std::vector<Eigen::Vector3d> pts;
        for (int y = v - 15; y <= v + 15; ++y)
          for (int x = u - 15; x <= u + 15; ++x) {
            const float z = s.frame_depth_m.at<float>(y, x);
            if (z > 0) pts.push_back(s.camera.Unproject(Eigen::Vector2d(x, y)) * z);
          }
        if (pts.size() < 31u * 31u) continue;
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const auto& p : pts) mean += p;
        mean /= static_cast<double>(pts.size());
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        const Eigen::Vector3d n = eig.eigenvectors().col(0);
        double worst = 0;
        for (const auto& p : pts) worst = std::max(worst, std::abs(n.dot(p - mean)));
        if (worst > 2e-4) continue;
        // Enough of the keyframe's points project near it (what placement needs).
        int near = 0;
        const Sim3d cam_from_kf(s.frame_from_kf);
        for (const auto& p : *s.live.points_in_kf) {
          const Eigen::Vector3d q = cam_from_kf * p;
          if (q.z() > 0 && (s.camera.Project(q) - Eigen::Vector2d(u, v)).norm() < 10) ++near;
        }
        if (near < 20) continue;
        Target t;
        t.pixel = Eigen::Vector2d(u, v);
        t.point_in_frame = s.camera.Unproject(t.pixel) * s.frame_depth_m.at<float>(v, u);
        t.normal_in_frame = n.dot(t.point_in_frame) < 0 ? n : -n;  // towards the camera
        return t;
      }
  return std::nullopt;
}

class ArWindowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!ArWindowAvailable()) GTEST_SKIP() << "OpenCV built without highgui windows";
    std::string why;
    x_ = testing::XSession::Open(&why);
    if (!x_)
      GTEST_SKIP() << "no X display (" << why
                   << "): run under xvfb-run (ctest does when xvfb-run is installed)";
  }

  // The newest map update the hub sent the window.
  std::optional<MapUpdate> LastUpdate() {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_update_;
  }
  std::optional<common::VirtualObject> ObjectNow(uint64_t id) {
    const auto u = LastUpdate();
    if (u)
      for (const auto& o : u->objects)
        if (o.id == id) return o;
    return std::nullopt;
  }

  // Pictures until one satisfies `done` (or 10 s).
  template <typename Done>
  common::Result<ArShown> WaitShown(ArWindow& window, Done done) {
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < deadline) {
      common::Result<ArShown> s = window.NextShown();
      if (!s.ok()) return s;
      if (done(*s)) return s;
    }
    return common::Status::Error("the window never showed what was expected");
  }

  std::unique_ptr<testing::XSession> x_;
  std::mutex mutex_;
  std::optional<MapUpdate> last_update_;  // guarded by mutex_
};

TEST_F(ArWindowTest, ClicksPlaceCubesOnTheSurfaceAndKeysEditThem) {
  const TestScene s = MakeScene();
  const std::optional<Target> first = FlatTarget(s, {}, 0);
  ASSERT_TRUE(first.has_value()) << "no flat patch in the rendered frame";

  ArWindow window;
  CollabHubOptions hub_options;
  hub_options.node_id = kNode;
  hub_options.on_map_update = [this, &window](const MapUpdate& u) {
    window.Publish(u);
    std::lock_guard<std::mutex> lock(mutex_);
    last_update_ = u;
  };
  CollabHub hub(hub_options, nullptr);
  ASSERT_TRUE(hub.Start().ok());

  ArWindowOptions options;
  options.title = kTitle;
  options.node_id = kNode;
  options.camera = s.camera;
  options.latest_frame = [&s] { return std::optional<ArLiveFrame>(s.live); };
  options.edit = [&hub](ArEdit e, ArEditReply r) { hub.OnArEdit(std::move(e), std::move(r)); };
  const common::Status started = window.Start(options);
  ASSERT_TRUE(started.ok()) << started.message();
  ASSERT_TRUE(x_->FindWindow(kTitle, 10.0)) << "the window never appeared on the X display";

  // The window shows the frame with the keyframe's points, and the screen shows the window.
  auto shown = WaitShown(window, [](const ArShown& a) { return a.frame_index == 42; });
  ASSERT_TRUE(shown.ok()) << shown.message();
  const cv::Mat& picture = shown->picture.bgr;
  ASSERT_GT(picture.rows, s.camera.height);
  EXPECT_GT(shown->picture.points_drawn, 2000);
  EXPECT_GT(CountGreen(picture), 2000);
  EXPECT_EQ(CountOrange(picture), 0);
  double diff = 1e9;
  for (int i = 0; i < 50 && diff > 2.0; ++i) {
    diff = MeanAbsDiff(x_->Grab(picture.cols, picture.rows), picture);
    if (diff > 2.0) (void)window.NextShown();
  }
  EXPECT_LT(diff, 2.0) << "the screen does not show the window's picture";

  // A click on the flat patch: a cube of this node, on the keyframe, where the ray meets
  // the surface.
  x_->Click(static_cast<int>(first->pixel.x()), static_cast<int>(first->pixel.y()));
  const uint64_t cube0 = uint64_t{kNode} << 32;
  shown =
      WaitShown(window, [&](const ArShown& a) { return !a.picture.objects.empty() && a.selected; });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_EQ(*shown->selected, cube0);
  std::optional<common::VirtualObject> placed = ObjectNow(cube0);
  ASSERT_TRUE(placed.has_value());
  EXPECT_EQ(placed->owner, kNode);
  EXPECT_EQ(placed->anchor, s.keyframe.id);
  const Rigid3d kf_from_frame = s.frame_from_kf.Inverse();
  const Eigen::Vector3d expected = kf_from_frame * first->point_in_frame;
  const double error_m = (placed->anchor_from_object.translation - expected).norm();
  EXPECT_LT(error_m, 1e-3) << "cube at " << placed->anchor_from_object.translation.transpose()
                           << ", surface point " << expected.transpose();
  const Eigen::Vector3d normal = placed->anchor_from_object.rotation * Eigen::Vector3d::UnitZ();
  EXPECT_GT(normal.dot(kf_from_frame.rotation * first->normal_in_frame),
            std::cos(3.0 * M_PI / 180));
  // Drawn where it was clicked, in the window's picture and on the screen.
  ASSERT_EQ(shown->picture.objects.size(), 1u);
  const ArObjectOnScreen box = shown->picture.objects[0];
  EXPECT_LT(box.min_u, first->pixel.x());
  EXPECT_GT(box.max_u, first->pixel.x());
  EXPECT_GT(box.max_v, first->pixel.y());
  const cv::Rect roi(
      cv::Point(std::max(0, static_cast<int>(box.min_u)), std::max(0, static_cast<int>(box.min_v))),
      cv::Point(std::min(639, static_cast<int>(box.max_u) + 1),
                std::min(479, static_cast<int>(box.max_v) + 1)));
  const int orange = CountOrange(shown->picture.bgr(roi));
  EXPECT_GT(orange, roi.area() / 4);
  // Nowhere else but the selection frame and its label around the cube.
  const cv::Rect around = (roi - cv::Point(25, 25) + cv::Size(50, 50)) & cv::Rect(0, 0, 640, 480);
  EXPECT_EQ(CountOrange(shown->picture.bgr), CountOrange(shown->picture.bgr(around)));
  int on_screen = 0;
  for (int i = 0; i < 50 && on_screen < orange / 2; ++i) {
    on_screen = CountOrange(x_->Grab(picture.cols, picture.rows)(roi));
    if (on_screen < orange / 2) (void)window.NextShown();
  }
  EXPECT_GT(on_screen, orange / 2) << "the cube is not on the screen";
  cv::imwrite(::testing::TempDir() + "/ar_window_test_placed.png",
              x_->Grab(picture.cols, picture.rows));

  // + makes the selected cube bigger (the hub resizes it), h hides the points.
  ASSERT_TRUE(x_->Key("plus"));
  shown = WaitShown(window, [&](const ArShown&) {
    const auto o = ObjectNow(cube0);
    return o && o->size > 1.2 * placed->size;
  });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_NEAR(ObjectNow(cube0)->size, 1.25 * placed->size, 1e-9);
  ASSERT_TRUE(x_->Key("h"));
  shown = WaitShown(window, [](const ArShown& a) { return !a.show_points; });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_EQ(shown->picture.points_drawn, 0);
  EXPECT_EQ(CountGreen(shown->picture.bgr), 0);
  EXPECT_GT(shown->picture.objects[0].max_u - shown->picture.objects[0].min_u,
            box.max_u - box.min_u);

  // A second cube elsewhere becomes the selection; a click on the first selects it again.
  const std::optional<Target> second = FlatTarget(s, {first->pixel}, 120);
  ASSERT_TRUE(second.has_value());
  x_->Click(static_cast<int>(second->pixel.x()), static_cast<int>(second->pixel.y()));
  const uint64_t cube1 = cube0 | 1;
  shown = WaitShown(window, [&](const ArShown& a) {
    return a.selected == cube1 && a.picture.objects.size() == 2;
  });
  ASSERT_TRUE(shown.ok()) << shown.message();
  const ArObjectOnScreen* first_box = nullptr;
  for (const auto& o : shown->picture.objects)
    if (o.object == cube0) first_box = &o;
  ASSERT_NE(first_box, nullptr);
  x_->Click(static_cast<int>(0.5 * (first_box->min_u + first_box->max_u)),
            static_cast<int>(0.5 * (first_box->min_v + first_box->max_v)));
  shown = WaitShown(window, [&](const ArShown& a) { return a.selected == cube0; });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_EQ(LastUpdate()->objects.size(), 2u);  // that click placed nothing

  // Delete removes the selected (first) cube, d then the other one.
  ASSERT_TRUE(x_->Key("Delete"));
  auto removed = [this](uint64_t id) {
    const auto o = ObjectNow(id);
    return o && o->removed;
  };
  shown = WaitShown(window, [&](const ArShown&) { return removed(cube0); });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_FALSE(removed(cube1));
  ASSERT_TRUE(x_->Key("d"));
  shown = WaitShown(window,
                    [&](const ArShown& a) { return removed(cube1) && a.picture.objects.empty(); });
  ASSERT_TRUE(shown.ok()) << shown.message();
  EXPECT_EQ(CountOrange(shown->picture.bgr), 0);

  // Esc closes the window; the node (here: the hub) carries on.
  ASSERT_TRUE(x_->Key("Escape"));
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (!window.closed() && Clock::now() < deadline)
    (void)window.NextShown(std::chrono::milliseconds(200));
  EXPECT_TRUE(window.closed());
  window.Stop();
  hub.Finish();
  const std::vector<common::VirtualObject> objects = hub.Objects();
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_TRUE(objects[0].removed && objects[1].removed);
}

TEST(ArWindow, RefusesToStartWithoutADisplay) {
  if (!ArWindowAvailable()) GTEST_SKIP() << "OpenCV built without highgui windows";
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display ? display : "";
  ArWindowOptions options;
  options.camera = tools::DefaultCamera(320, 240);
  unsetenv("DISPLAY");
  ArWindow unset;
  const common::Status no_display = unset.Start(options);
  // A display that is not there: refused too, not a crash (highgui's Qt backend aborts).
  setenv("DISPLAY", ":4093", 1);
  ArWindow absent;
  const common::Status no_server = absent.Start(options);
  if (!saved.empty())
    setenv("DISPLAY", saved.c_str(), 1);
  else
    unsetenv("DISPLAY");
  ASSERT_FALSE(no_display.ok());
  EXPECT_NE(no_display.message().find("needs an X display"), std::string::npos)
      << no_display.message();
  ASSERT_FALSE(no_server.ok());
  EXPECT_NE(no_server.message().find("cannot open the X display"), std::string::npos)
      << no_server.message();
  EXPECT_TRUE(unset.closed());
}

}  // namespace
}  // namespace dslam::enode
