// Headless map pictures: the scene built from map updates, the snapshots before and after a
// merge (both maps in their own colours), and the MapVisuals writer (snapshots, keyframe
// dumps) as the enode drives it.
#include <gtest/gtest.h>

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/wire/keyframe_file.h"
#include "enode/viewer/map_scene.h"
#include "enode/viewer/map_snapshot.h"
#include "enode/viewer/map_visuals.h"
#include "two_maps.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

// Pixels of exactly this BGR colour.
int CountColour(const cv::Mat& image, const cv::Scalar& c) {
  cv::Mat mask;
  cv::inRange(image, c, c, mask);
  return cv::countNonZero(mask);
}

TEST(MapScene, PointsAndKeyframesByOwnerInTheMapFrame) {
  SceneBuilder builder;
  const MapScene scene = builder.Build(testing::TwoMaps(true), std::nullopt);
  ASSERT_EQ(scene.owners.size(), 2u);
  EXPECT_EQ(scene.owners[0], 1u);
  EXPECT_EQ(scene.Slot(2), 1);
  EXPECT_EQ(scene.keyframes_per_owner.at(1), 3);
  EXPECT_EQ(scene.keyframes_per_owner.at(2), 3);
  EXPECT_EQ(scene.points_per_owner.at(1), scene.points_per_owner.at(2));
  EXPECT_LE(scene.points_per_owner.at(1), 3 * 3000);
  EXPECT_EQ(scene.edges.size(), 2u);
  // Every point lies on the plane z = 2 of the map; peers' points right of x = 1.
  for (size_t i = 0; i < scene.points.size(); ++i) {
    ASSERT_NEAR(scene.points[i].z(), 2.0, 1e-4);
    if (scene.point_slot[i] == 1) {
      ASSERT_GT(scene.points[i].x(), 0.2);
    }
  }
  EXPECT_NEAR(scene.keyframes[0].depth, 2.0, 1e-6);
}

TEST(MapSnapshot, BeforeAndAfterAMergeDifferAndShowBothColours) {
  SceneBuilder builder;
  const MapScene before = builder.Build(testing::TwoMaps(false), std::nullopt);
  const MapScene after = builder.Build(testing::TwoMaps(true), std::nullopt);
  const cv::Scalar own = OwnerPalette(0).points, peer = OwnerPalette(1).points;
  EXPECT_NE(own, peer);
  for (auto render : {&RenderTopView, &RenderPerspectiveView}) {
    const cv::Mat a = render(before, {});
    const cv::Mat b = render(after, {});
    ASSERT_EQ(a.size(), cv::Size(960, 720));
    EXPECT_GT(CountColour(a, own), 2000);
    // The legend's swatch is all of the peer colour before the merge (there is none).
    EXPECT_EQ(CountColour(a, peer), 0);
    EXPECT_GT(CountColour(b, own), 1000);
    EXPECT_GT(CountColour(b, peer), 1000);
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    EXPECT_GT(cv::countNonZero(diff), 10000);
  }
}

TEST(MapVisuals, WritesSnapshotsAtMergesAndTheEndAndDumpsKeyframes) {
  const fs::path dir = fs::temp_directory_path() / ("map_visuals_test_" + std::to_string(getpid()));
  fs::remove_all(dir);
  MapVisuals visuals;
  MapVisualsOptions o;
  o.node_id = 1;
  o.snapshots_dir = (dir / "snapshots").string();
  o.dump_keyframes_dir = (dir / "keyframes").string();
  ASSERT_TRUE(visuals.Start(o).ok());
  const MapUpdate before = testing::TwoMaps(false);
  for (const auto& k : before.keyframes) visuals.OnOwnKeyframe(k.keyframe);
  MapUpdate routine = before;
  routine.reason = MapUpdate::Reason::kOwnKeyframe;
  visuals.OnMapUpdate(routine);  // no picture for every keyframe
  visuals.OnMapUpdate(before);
  visuals.OnMapUpdate(testing::TwoMaps(true));
  MapUpdate final_map = testing::TwoMaps(true);
  final_map.reason = MapUpdate::Reason::kFinal;
  ASSERT_TRUE(visuals.Finish(final_map).ok());

  const std::vector<std::string> expected = {"merge1_before", "merge1_after", "final"};
  EXPECT_EQ(visuals.snapshot_files().size(), 2 * expected.size());
  for (const std::string& name : expected)
    for (const char* view : {"_top.png", "_perspective.png"}) {
      const cv::Mat image = cv::imread((dir / "snapshots" / (name + std::string(view))).string());
      ASSERT_FALSE(image.empty()) << name << view;
      EXPECT_GT(CountColour(image, OwnerPalette(0).points), 1000) << name << view;
    }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "snapshots"), fs::directory_iterator()), 6);
  const cv::Mat b = cv::imread((dir / "snapshots" / "merge1_before_top.png").string());
  const cv::Mat a = cv::imread((dir / "snapshots" / "merge1_after_top.png").string());
  EXPECT_EQ(CountColour(b, OwnerPalette(1).points), 0);
  EXPECT_GT(CountColour(a, OwnerPalette(1).points), 1000);
  for (const auto& k : before.keyframes) {
    auto back = common::ReadKeyframeFile((dir / "keyframes" / common::KeyframeFileName(k.keyframe->id)).string());
    ASSERT_TRUE(back.ok()) << back.message();
    EXPECT_EQ(back->id, k.keyframe->id);
    EXPECT_EQ(cv::countNonZero(back->inv_depth > 0), cv::countNonZero(k.keyframe->inv_depth > 0));
  }
  fs::remove_all(dir);
}

TEST(MapVisuals, RefusesAFolderItCannotCreate) {
  MapVisuals visuals;
  MapVisualsOptions o;
  o.snapshots_dir = "/proc/no-such-place/snapshots";
  const common::Status s = visuals.Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("--map-snapshots"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace dslam::enode
