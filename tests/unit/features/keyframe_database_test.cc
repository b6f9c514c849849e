#include "common/features/keyframe_database.h"

#include <random>

#include <gtest/gtest.h>

#include "common/features/feature_extraction.h"
#include "textured_scene.h"

namespace dslam::common {
namespace {

using test::RandomSiftDescriptors;

cv::Mat Perturb(const cv::Mat& d, float sigma, std::mt19937* rng) {
  std::normal_distribution<float> g(0.f, sigma);
  cv::Mat out = d.clone();
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) out.at<float>(r, c) = std::max(0.f, out.at<float>(r, c) + g(*rng));
  return out;
}

TEST(KeyframeDatabase, FindsTheRightKeyframeAmongManyIncrementally) {
  std::mt19937 rng(11);
  // Approximate search: 64 checks keep the recall well above the bound below.
  KeyframeDatabaseOptions options;
  options.checks = 64;
  KeyframeDatabase db(options);
  std::vector<cv::Mat> sets;
  for (uint32_t k = 0; k < 300; ++k) {
    sets.push_back(RandomSiftDescriptors(200, &rng));
    ASSERT_TRUE(db.Add(KeyframeId{2, k}, sets.back()).ok());
    if (k == 99) {  // query in the middle of the growth too
      const Result<std::vector<KeyframeMatches>> r = db.Query(Perturb(sets[42], 12.f, &rng), 20);
      ASSERT_TRUE(r.ok());
      ASSERT_FALSE(r->empty());
      EXPECT_EQ(r->front().id, (KeyframeId{2, 42}));
    }
  }
  EXPECT_EQ(db.NumKeyframes(), 300u);
  EXPECT_EQ(db.NumDescriptors(), 300u * 200u);
  for (uint32_t target : {7u, 150u, 299u}) {
    // Half the query's descriptors are noisy copies of the target's, half are new.
    cv::Mat query;
    cv::vconcat(Perturb(sets[target].rowRange(0, 100), 12.f, &rng), RandomSiftDescriptors(100, &rng),
                query);
    const Result<std::vector<KeyframeMatches>> r = db.Query(query, 10);
    ASSERT_TRUE(r.ok()) << r.message();
    ASSERT_EQ(r->size(), 1u) << "only the target should have >= 10 matches";
    EXPECT_EQ(r->front().id, (KeyframeId{2, target}));
    int correct = 0;
    for (const FeatureMatch& m : r->front().matches) correct += m.query == m.train;
    EXPECT_GE(correct, 70);  // approximate search (checks = 64)
    EXPECT_GE(correct, static_cast<int>(r->front().matches.size()) - 2);
  }
  // Unrelated descriptors: no keyframe reaches the threshold.
  const Result<std::vector<KeyframeMatches>> none = db.Query(RandomSiftDescriptors(200, &rng), 10);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(KeyframeDatabase, RatioTestIsPerKeyframe) {
  // Two keyframes holding the same descriptors (one place seen twice): both must match.
  std::mt19937 rng(12);
  const cv::Mat d = RandomSiftDescriptors(100, &rng);
  KeyframeDatabase db;
  ASSERT_TRUE(db.Add(KeyframeId{1, 0}, d).ok());
  ASSERT_TRUE(db.Add(KeyframeId{1, 1}, Perturb(d, 4.f, &rng)).ok());
  ASSERT_TRUE(db.Add(KeyframeId{1, 2}, RandomSiftDescriptors(100, &rng)).ok());
  const Result<std::vector<KeyframeMatches>> r = db.Query(Perturb(d, 8.f, &rng), 10);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->size(), 2u);
  EXPECT_GE(r->at(0).matches.size(), 90u);
  EXPECT_GE(r->at(1).matches.size(), 90u);
}

TEST(KeyframeDatabase, MatchesRenderedKeyframesAndSkipsItself) {
  const PinholeCamera camera = test::TestCamera();
  KeyframeDatabase db;
  FeatureExtractionOptions fo;
  std::vector<Keyframe> kfs;
  for (uint32_t k = 0; k < 12; ++k) {
    Keyframe kf = test::MakeKeyframe({3, k}, test::MakePlane(100 + k), camera,
                                     test::LookAtPlane(0, 0, 2.0));
    ASSERT_TRUE(ExtractKeyframeFeatures(fo, &kf).ok());
    ASSERT_TRUE(db.Add(kf).ok());
    kfs.push_back(std::move(kf));
  }
  EXPECT_FALSE(db.Add(kfs[0]).ok()) << "duplicate id";
  // A new view of texture 105 from another pose.
  Keyframe query = test::MakeKeyframe({4, 0}, test::MakePlane(105), camera,
                                      test::LookAtPlane(0.15, 0.1, 1.8, 0.25, 0.1));
  ASSERT_TRUE(ExtractKeyframeFeatures(fo, &query).ok());
  Result<std::vector<KeyframeMatches>> r = db.QueryKeyframe(query, 15);
  ASSERT_TRUE(r.ok());
  ASSERT_GE(r->size(), 1u);
  EXPECT_EQ(r->front().id, (KeyframeId{3, 5}));
  EXPECT_GE(r->front().matches.size(), 40u);
  // Chance ratio-test matches to other textures stay far below the true keyframe's.
  for (size_t i = 1; i < r->size(); ++i)
    EXPECT_LT(r->at(i).matches.size(), r->front().matches.size() / 3);
  // A keyframe already in the database does not find itself, and an unrelated texture
  // finds nothing.
  r = db.QueryKeyframe(kfs[3], 15);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
  Keyframe other = test::MakeKeyframe({4, 1}, test::MakePlane(999), camera,
                                      test::LookAtPlane(0, 0, 2.0));
  ASSERT_TRUE(ExtractKeyframeFeatures(fo, &other).ok());
  r = db.QueryKeyframe(other, 30);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
}

TEST(KeyframeDatabase, OrbWithLsh) {
  const PinholeCamera camera = test::TestCamera();
  KeyframeDatabaseOptions options;
  options.type = DescriptorType::kOrb;
  KeyframeDatabase db(options);
  FeatureExtractionOptions fo;
  fo.type = DescriptorType::kOrb;
  for (uint32_t k = 0; k < 8; ++k) {
    Keyframe kf = test::MakeKeyframe({3, k}, test::MakePlane(200 + k), camera,
                                     test::LookAtPlane(0, 0, 2.0));
    ASSERT_TRUE(ExtractKeyframeFeatures(fo, &kf).ok());
    ASSERT_TRUE(db.Add(kf).ok());
  }
  Keyframe query = test::MakeKeyframe({4, 0}, test::MakePlane(203), camera,
                                      test::LookAtPlane(0.1, 0.05, 1.9, 0.1));
  ASSERT_TRUE(ExtractKeyframeFeatures(fo, &query).ok());
  const Result<std::vector<KeyframeMatches>> r = db.QueryKeyframe(query, 15);
  ASSERT_TRUE(r.ok());
  ASSERT_FALSE(r->empty());
  EXPECT_EQ(r->front().id, (KeyframeId{3, 3}));
  for (size_t i = 1; i < r->size(); ++i) EXPECT_LT(r->at(i).matches.size(), r->front().matches.size() / 3);
}

TEST(KeyframeDatabase, RejectsWrongDescriptors) {
  KeyframeDatabase db;
  EXPECT_FALSE(db.Add(KeyframeId{1, 1}, cv::Mat::zeros(5, 32, CV_8U)).ok());
  EXPECT_FALSE(db.Query(cv::Mat::zeros(5, 64, CV_32F)).ok());
  KeyframeDatabaseOptions bad;
  bad.knn = 1;
  EXPECT_FALSE(bad.Check().ok());
  // Empty database, empty query: no matches, no error.
  const Result<std::vector<KeyframeMatches>> r = db.Query(cv::Mat::zeros(3, 128, CV_32F));
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
}

}  // namespace
}  // namespace dslam::common
