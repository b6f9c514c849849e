// The mnode's overlap detector with SIFT and ORB nodes side by side (enode --descriptor):
// each node's database takes the type of its first keyframe with features, and a keyframe
// is matched against the databases of its own type only, so one mnode serves both.
#include <gtest/gtest.h>

#include "mnode/overlap_detection/overlap_detector.h"
#include "render/paths.h"
#include "support/rendered_keyframe.h"

namespace dslam::mnode {
namespace {

using common::DescriptorType;
using common::KeyframeId;
using common::KeyframePtr;

class DescriptorTypesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_ = tools::DefaultCamera(640, 480);
    auto scene = tools::BuildScene({});
    ASSERT_TRUE(scene.ok()) << scene.message();
    scene_ = std::make_unique<tools::Scene>(std::move(*scene));
  }

  // Path A at 2.0 s ("a") or path A rolled by 20 deg at 2.1 s ("b"): the same place.
  KeyframePtr Render(bool b, DescriptorType type, KeyframeId id) {
    tools::Rasteriser r(scene_.get(), camera_);
    auto spec = tools::FindSequence(b ? "S01-A-P20" : "S01-A-0");
    CHECK(spec.ok());
    common::FeatureExtractionOptions features;
    features.type = type;
    features.max_features = 300;
    features.max_detections = 1200;
    return std::make_shared<common::Keyframe>(testing::RenderedKeyframe(
        r, camera_, tools::WorldFromCam(*spec, b ? 2.1 : 2.0), id, features));
  }

  static double RotationErrorDeg(const KeyframePtr& query, const KeyframePtr& match,
                                 const DetectedOverlap& o) {
    const common::Sim3d truth = query->map_from_kf.Inverse() * match->map_from_kf;
    return common::RotationAngle((truth.Inverse() * o.query_from_match).rotation) * 180 / M_PI;
  }

  common::PinholeCamera camera_;
  std::unique_ptr<tools::Scene> scene_;
};

TEST_F(DescriptorTypesTest, EachTypeIsMatchedAgainstItsOwnTypeOnly) {
  OverlapDetectorOptions options;
  options.threads = 2;
  OverlapDetector detector(options);
  const KeyframePtr sift_a = Render(false, DescriptorType::kSift, {1, 0});
  const KeyframePtr orb_a = Render(false, DescriptorType::kOrb, {2, 0});
  const KeyframePtr sift_b = Render(true, DescriptorType::kSift, {3, 0});
  const KeyframePtr orb_b = Render(true, DescriptorType::kOrb, {4, 0});
  ASSERT_EQ(orb_a->descriptor_type, DescriptorType::kOrb);
  ASSERT_GT(orb_a->features.size(), 100u);

  for (const KeyframePtr& first : {sift_a, orb_a}) {
    auto found = detector.Process(first);
    ASSERT_TRUE(found.ok()) << found.message();
    EXPECT_TRUE(found->empty()) << "nothing of " << first->id.ToString() << "'s type to match yet";
  }
  // The same place seen by a SIFT node and by an ORB node: each finds the node of its type.
  for (const auto& [query, expected] : {std::pair{sift_b, sift_a}, std::pair{orb_b, orb_a}}) {
    auto found = detector.Process(query);
    ASSERT_TRUE(found.ok()) << found.message();
    ASSERT_EQ(found->size(), 1u) << query->id.ToString();
    const DetectedOverlap& o = (*found)[0];
    EXPECT_EQ(o.match, expected->id);
    EXPECT_GT(o.inliers, query->descriptor_type == DescriptorType::kOrb ? options.orb_min_inliers
                                                                         : options.min_inliers);
    EXPECT_LT(RotationErrorDeg(query, expected, o), 1.0);
  }
}

TEST_F(DescriptorTypesTest, AKeyframeOfAnotherTypeThanItsNodesIsKeptButNotMatched) {
  OverlapDetector detector({});
  ASSERT_TRUE(detector.Process(Render(false, DescriptorType::kOrb, {1, 0})).ok());
  // Node 1 (ORB) now sends SIFT: stored, not indexed, so a SIFT query of that view finds
  // nothing in node 1's database.
  const KeyframePtr switched = Render(false, DescriptorType::kSift, {1, 1});
  auto stored = detector.Process(switched);
  ASSERT_TRUE(stored.ok()) << stored.message();
  EXPECT_EQ(detector.NumKeyframes(1), 2u);
  EXPECT_EQ(detector.Find(switched->id), switched);
  auto found = detector.Process(Render(true, DescriptorType::kSift, {2, 0}));
  ASSERT_TRUE(found.ok()) << found.message();
  EXPECT_TRUE(found->empty());
}

}  // namespace
}  // namespace dslam::mnode
