#include <gtest/gtest.h>

#include "mnode/overlap_detection/overlap_detector.h"
#include "render/paths.h"
#include "support/rendered_keyframe.h"

namespace dslam::mnode {
namespace {

using common::KeyframeId;
using common::Sim3d;

class OverlapDetectorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_ = tools::DefaultCamera(640, 480);
    auto scene = tools::BuildScene({});
    ASSERT_TRUE(scene.ok()) << scene.message();
    scene_ = std::make_unique<tools::Scene>(std::move(*scene));
    tools::SceneOptions other;
    other.seed = 99;
    auto other_scene = tools::BuildScene(other);
    ASSERT_TRUE(other_scene.ok());
    other_scene_ = std::make_unique<tools::Scene>(std::move(*other_scene));
  }

  common::Keyframe Render(const tools::Scene& scene, const std::string& sequence, double t,
                          KeyframeId id) {
    tools::Rasteriser r(&scene, camera_);
    auto spec = tools::FindSequence(sequence);
    CHECK(spec.ok());
    return testing::RenderedKeyframe(r, camera_, tools::WorldFromCam(*spec, t), id);
  }

  common::PinholeCamera camera_;
  std::unique_ptr<tools::Scene> scene_, other_scene_;
};

TEST_F(OverlapDetectorTest, FindsTheOverlapBetweenTwoNodesWithTheTrueTransform) {
  OverlapDetectorOptions options;
  options.threads = 1;
  OverlapDetector detector(options);
  // Node 1 flies path A; node 2 path A rolled 20 degrees (same place, other start time).
  auto a = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-0", 2.0, {1, 0}));
  auto b = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-P20", 2.1, {2, 0}));
  ASSERT_GT(a->features.size(), 50u);
  auto first = detector.Process(a);
  ASSERT_TRUE(first.ok()) << first.message();
  EXPECT_TRUE(first->empty());
  auto found = detector.Process(b);
  ASSERT_TRUE(found.ok()) << found.message();
  ASSERT_EQ(found->size(), 1u);
  const DetectedOverlap& o = (*found)[0];
  EXPECT_EQ(o.query, b->id);
  EXPECT_EQ(o.match, a->id);
  EXPECT_FALSE(o.same_node());
  EXPECT_GT(o.inliers, 10);
  // Keyframe poses are metric ground truth here, so the estimate must match them.
  const Sim3d truth = b->map_from_kf.Inverse() * a->map_from_kf;  // query_from_match
  const Sim3d err = truth.Inverse() * o.query_from_match;
  EXPECT_LT(common::RotationAngle(err.rotation) * 180 / M_PI, 0.5);
  EXPECT_LT(err.translation.norm(), 0.01);
  EXPECT_LT(std::abs(err.scale - 1.0), 0.01);
  // A pixel of each keyframe's camera, as the map transform's ray refinement weighs bearings.
  EXPECT_DOUBLE_EQ(o.bearing_sigma_query, 2.0 / (b->camera.fx + b->camera.fy));
  EXPECT_DOUBLE_EQ(o.bearing_sigma_match, 2.0 / (a->camera.fx + a->camera.fy));
  EXPECT_EQ(detector.NumKeyframes(1), 1u);
  EXPECT_EQ(detector.NumKeyframes(2), 1u);
}

TEST_F(OverlapDetectorTest, FindsTheOverlapBetweenPathsAAndBWhereTheyMeet) {
  // Paths A and B come closest about 3 s in; their views then share about a quarter of
  // the image.
  OverlapDetector detector({});
  auto a = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-P20", 3.0, {1, 0}));
  auto b = std::make_shared<common::Keyframe>(Render(*scene_, "S01-B-0", 3.25, {2, 0}));
  ASSERT_TRUE(detector.Process(a).ok());
  auto found = detector.Process(b);
  ASSERT_TRUE(found.ok()) << found.message();
  ASSERT_EQ(found->size(), 1u);
  const Sim3d truth = b->map_from_kf.Inverse() * a->map_from_kf;
  const Sim3d err = truth.Inverse() * (*found)[0].query_from_match;
  EXPECT_LT(common::RotationAngle(err.rotation) * 180 / M_PI, 1.0);
  EXPECT_LT(err.translation.norm(), 0.01);
}

TEST_F(OverlapDetectorTest, NoOverlapBetweenDisjointScenesOrWithNeighbours) {
  OverlapDetectorOptions options;
  options.threads = 2;
  OverlapDetector detector(options);
  auto a = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-0", 2.0, {1, 0}));
  // The same node's next keyframe: a neighbour, not a loop closure.
  auto a2 = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-0", 2.2, {1, 1}));
  auto other = std::make_shared<common::Keyframe>(Render(*other_scene_, "S01-C-0", 5.0, {3, 0}));
  ASSERT_TRUE(detector.Process(a).ok());
  auto neighbours = detector.Process(a2);
  ASSERT_TRUE(neighbours.ok());
  EXPECT_TRUE(neighbours->empty());
  auto disjoint = detector.Process(other);
  ASSERT_TRUE(disjoint.ok());
  EXPECT_TRUE(disjoint->empty()) << "matched " << (*disjoint)[0].match.ToString();
  // Inserting a keyframe twice is refused.
  EXPECT_FALSE(detector.Insert(a).ok());
}

TEST_F(OverlapDetectorTest, SameNodeRevisitIsALoopClosure) {
  OverlapDetectorOptions options;
  options.loop_min_gap = 5;
  OverlapDetector detector(options);
  auto early = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-0", 2.0, {1, 0}));
  auto late = std::make_shared<common::Keyframe>(Render(*scene_, "S01-A-0", 2.05, {1, 40}));
  ASSERT_TRUE(detector.Process(early).ok());
  auto found = detector.Process(late);
  ASSERT_TRUE(found.ok());
  ASSERT_EQ(found->size(), 1u);
  EXPECT_TRUE((*found)[0].same_node());
}

}  // namespace
}  // namespace dslam::mnode
