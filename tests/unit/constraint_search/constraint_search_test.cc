#include "enode/constraint_search/constraint_search.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "common/features/feature_extraction.h"
#include "textured_scene.h"

namespace dslam::enode {
namespace {

using common::Keyframe;
using common::KeyframeId;
using common::KeyframePtr;
using common::Sim3d;

constexpr int kNumKeyframes = 12;

// Keyframes on a circle of radius 1.2 m, 2 m above a large textured plane, each with its own
// depth unit; their map poses drift so that the last is far from the first in the map.
class ConstraintSearchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    plane_ = new test::TexturedPlane(test::MakePlane(31, 2048, 0.003));
    const common::PinholeCamera camera = test::TestCamera();
    const Sim3d drift(Eigen::Quaterniond(Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(0.3, 0.15, 0.0), 1.0);
    keyframes_ = new std::vector<KeyframePtr>();
    truth_ = new std::vector<Sim3d>();
    Sim3d accumulated;
    for (int i = 0; i < kNumKeyframes; ++i) {
      const double a = 2.0 * M_PI * i / kNumKeyframes;
      const common::Rigid3d cam_from_world =
          test::LookAtPlane(1.2 * std::cos(a), 1.2 * std::sin(a), 2.0, a, 0.05 * std::sin(2 * a));
      const double depth_scale = 1.0 + 0.1 * i;
      Keyframe kf = test::MakeKeyframe({1, static_cast<uint32_t>(i)}, *plane_, camera,
                                       cam_from_world, depth_scale);
      CHECK(common::ExtractKeyframeFeatures({}, &kf).ok());
      truth_->push_back(kf.map_from_kf);
      kf.map_from_kf = accumulated * kf.map_from_kf;
      accumulated = drift * accumulated;
      keyframes_->push_back(std::make_shared<const Keyframe>(std::move(kf)));
    }
  }
  // Every keyframe but the last, added to `search`'s database; the map snapshot they make.
  static std::vector<KeyframePtr> AddAllButLast(ConstraintSearch* search) {
    std::vector<KeyframePtr> map;
    for (int i = 0; i + 1 < kNumKeyframes; ++i) {
      EXPECT_TRUE(search->AddKeyframe(*(*keyframes_)[i]).ok());
      map.push_back((*keyframes_)[i]);
    }
    return map;
  }
  static void TearDownTestSuite() {
    delete plane_;
    delete keyframes_;
    delete truth_;
  }

  // True new_from_other for the edge from keyframe i to keyframe j.
  static Sim3d TrueEdge(int i, int j) { return (*truth_)[i].Inverse() * (*truth_)[j]; }

  static test::TexturedPlane* plane_;
  static std::vector<KeyframePtr>* keyframes_;
  static std::vector<Sim3d>* truth_;
};
test::TexturedPlane* ConstraintSearchTest::plane_ = nullptr;
std::vector<KeyframePtr>* ConstraintSearchTest::keyframes_ = nullptr;
std::vector<Sim3d>* ConstraintSearchTest::truth_ = nullptr;

TEST_F(ConstraintSearchTest, FindsNeighbourAndLoopClosureEdges) {
  ConstraintSearchOptions options;
  options.max_neighbours = 2;
  ConstraintSearch search(options);
  const std::vector<KeyframePtr> map = AddAllButLast(&search);
  const Keyframe& last = *keyframes_->back();
  // In the drifted map the first keyframe is far away: only the database can find it.
  ASSERT_GT((last.map_from_kf.translation - (*keyframes_)[0]->map_from_kf.translation).norm(), 2.5);

  const auto r = search.FindConstraints(last, map);
  ASSERT_TRUE(r.ok()) << r.message();
  bool neighbour_10 = false, loop_0 = false;
  for (const FoundConstraint& c : *r) {
    const int j = static_cast<int>(c.edge.to.local);
    EXPECT_EQ(c.edge.from, last.id);
    neighbour_10 |= c.kind == ConstraintKind::kNeighbour && j == kNumKeyframes - 2;
    loop_0 |= c.kind == ConstraintKind::kLoopClosure && j == 0;
    if (c.kind == ConstraintKind::kLoopClosure) {
      // Only keyframes whose views truly overlap the last one (up to 3 steps around).
      EXPECT_TRUE(j <= 2 || j >= kNumKeyframes - 4) << j;
    }
    const Sim3d expected = TrueEdge(kNumKeyframes - 1, j);
    const Sim3d err = c.edge.from_from_to * expected.Inverse();
    EXPECT_LT(common::RotationAngle(err.rotation) * 180.0 / M_PI, 1.0) << j;
    EXPECT_NEAR(c.edge.from_from_to.scale, expected.scale, 0.02 * expected.scale) << j;
    EXPECT_LT((c.edge.from_from_to.translation - expected.translation).norm(),
              0.03 * common::MedianFeatureDepth(last)) << j;
    EXPECT_GE(c.inliers, options.min_inliers);
    // Information: symmetric positive definite, growing with the inliers.
    EXPECT_TRUE(c.edge.information.isApprox(c.edge.information.transpose()));
    EXPECT_EQ(Eigen::LLT<common::Matrix7d>(c.edge.information).info(), Eigen::Success);
  }
  EXPECT_TRUE(neighbour_10);
  EXPECT_TRUE(loop_0);
}

TEST_F(ConstraintSearchTest, SkippedKeyframesGetNoEdge) {
  // The keyframes the local window related the new one with get no edge; the others keep
  // theirs.
  ConstraintSearchOptions options;
  options.max_neighbours = 2;
  ConstraintSearch search(options);
  const std::vector<KeyframePtr> map = AddAllButLast(&search);
  const Keyframe& last = *keyframes_->back();
  const KeyframeId first = (*keyframes_)[0]->id, previous = (*keyframes_)[kNumKeyframes - 2]->id;
  auto edges_to = [&](const std::vector<KeyframeId>& skip) {
    const auto r = search.FindConstraints(last, map, skip);
    EXPECT_TRUE(r.ok()) << r.message();
    std::vector<KeyframeId> to;
    if (r.ok())
      for (const FoundConstraint& c : *r) to.push_back(c.edge.to);
    return to;
  };
  auto has = [](const std::vector<KeyframeId>& v, KeyframeId id) {
    return std::find(v.begin(), v.end(), id) != v.end();
  };
  const std::vector<KeyframeId> all = edges_to({});
  EXPECT_TRUE(has(all, previous));
  EXPECT_TRUE(has(all, first));
  const std::vector<KeyframeId> without_previous = edges_to({previous});
  EXPECT_FALSE(has(without_previous, previous));
  EXPECT_TRUE(has(without_previous, first));
  const std::vector<KeyframeId> without_both = edges_to({previous, first});
  EXPECT_FALSE(has(without_both, previous));
  EXPECT_FALSE(has(without_both, first));
}

TEST_F(ConstraintSearchTest, UnrelatedKeyframeGetsNoConstraints) {
  ConstraintSearch search;
  std::vector<KeyframePtr> map;
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(search.AddKeyframe(*(*keyframes_)[i]).ok());
    map.push_back((*keyframes_)[i]);
  }
  // Same pose as keyframe 0 (so it has pose neighbours) but another scene.
  Keyframe other = test::MakeKeyframe({2, 0}, test::MakePlane(555), test::TestCamera(),
                                      (*truth_)[0].ToRigid().Inverse());
  other.map_from_kf = (*keyframes_)[0]->map_from_kf;
  ASSERT_TRUE(common::ExtractKeyframeFeatures({}, &other).ok());
  const auto r = search.FindConstraints(other, map);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
  // A keyframe without features is an error, not an empty answer.
  Keyframe bare;
  EXPECT_FALSE(search.FindConstraints(bare, map).ok());
}

TEST_F(ConstraintSearchTest, RelocalisesFrameAtKnownPose) {
  ConstraintSearch search;
  std::vector<KeyframePtr> map;
  for (const KeyframePtr& kf : *keyframes_) {
    ASSERT_TRUE(search.AddKeyframe(*kf).ok());
    map.push_back(kf);
  }
  // A frame between keyframes 3 and 4, lower and rotated.
  const double a = 2.0 * M_PI * 3.4 / kNumKeyframes;
  const common::Rigid3d frame_from_world =
      test::LookAtPlane(1.1 * std::cos(a), 1.1 * std::sin(a), 1.8, a + 0.1, -0.08);
  const test::RenderedView view = test::RenderPlane(*plane_, test::TestCamera(), frame_from_world);
  const auto r = search.Relocalise(view.image, test::TestCamera(), map);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE(r->keyframe.local == 3 || r->keyframe.local == 4) << r->keyframe.ToString();
  EXPECT_GE(r->inliers, 40);
  // Against the truth, in the keyframe's own units: frame_from_kf = frame_from_world *
  // world_from_kf (the keyframe's true map_from_kf is world_from_kf with its depth scale).
  const Sim3d& world_from_kf = (*truth_)[r->keyframe.local];
  const Sim3d expected = Sim3d(frame_from_world) * world_from_kf;
  const Eigen::Vector3d t_true = expected.translation / expected.scale;
  EXPECT_LT(common::RotationAngle(r->frame_from_kf.rotation * expected.rotation.conjugate()) * 180.0 / M_PI, 0.5);
  EXPECT_LT((r->frame_from_kf.translation - t_true).norm(), 0.01 * t_true.norm() + 0.005);
  // An unrelated image does not relocalise.
  const test::RenderedView lost =
      test::RenderPlane(test::MakePlane(556), test::TestCamera(), frame_from_world);
  EXPECT_FALSE(search.Relocalise(lost.image, test::TestCamera(), map).ok());
}

}  // namespace
}  // namespace dslam::enode
