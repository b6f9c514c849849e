#include "common/features/kd_forest.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace dslam::common {
namespace {

constexpr int kDims = 128;

// SIFT-like rows as OpenCV makes them: non-negative whole numbers in 0..255.
std::vector<float> RandomRows(int n, std::mt19937* rng) {
  std::gamma_distribution<float> g(0.6f, 1.f);
  std::vector<float> out(static_cast<size_t>(n) * kDims);
  for (int r = 0; r < n; ++r) {
    float* row = &out[static_cast<size_t>(r) * kDims];
    double norm = 0.0;
    for (int c = 0; c < kDims; ++c) {
      row[c] = g(*rng);
      norm += row[c] * row[c];
    }
    const float scale = static_cast<float>(512.0 / std::sqrt(norm));
    for (int c = 0; c < kDims; ++c) row[c] = std::min(255.f, std::round(row[c] * scale));
  }
  return out;
}

// Rows around `centers` cluster centres (a more structured, SIFT-like distribution).
std::vector<float> ClusteredRows(int n, int centers, float sigma, std::mt19937* rng) {
  const std::vector<float> c = RandomRows(centers, rng);
  std::normal_distribution<float> noise(0.f, sigma);
  std::uniform_int_distribution<int> pick(0, centers - 1);
  std::vector<float> out(static_cast<size_t>(n) * kDims);
  for (int r = 0; r < n; ++r) {
    const float* center = &c[static_cast<size_t>(pick(*rng)) * kDims];
    for (int d = 0; d < kDims; ++d)
      out[static_cast<size_t>(r) * kDims + d] = std::clamp(std::round(center[d] + noise(*rng)), 0.f, 255.f);
  }
  return out;
}

// Noisy copies of `count` random rows of `rows` (as another view of the same features).
std::vector<float> NoisyCopies(const std::vector<float>& rows, int count, float sigma,
                               std::mt19937* rng) {
  const int n = static_cast<int>(rows.size() / kDims);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::normal_distribution<float> noise(0.f, sigma);
  std::vector<float> out(static_cast<size_t>(count) * kDims);
  for (int q = 0; q < count; ++q) {
    const float* src = &rows[static_cast<size_t>(pick(*rng)) * kDims];
    for (int d = 0; d < kDims; ++d)
      out[static_cast<size_t>(q) * kDims + d] = std::clamp(std::round(src[d] + noise(*rng)), 0.f, 255.f);
  }
  return out;
}

float BruteDistance(const float* a, const float* b) {
  float s = 0.f;
  for (int d = 0; d < kDims; ++d) s += (a[d] - b[d]) * (a[d] - b[d]);
  return s;
}

KdForest BuildIncrementally(const std::vector<float>& rows, int chunk, KdForestOptions options = {}) {
  KdForest forest(kDims, options);
  const size_t n = rows.size() / kDims;
  for (size_t i = 0; i < n; i += chunk)
    forest.Add(&rows[i * kDims], std::min<size_t>(chunk, n - i));
  return forest;
}

// Fraction of queries whose approximate nearest neighbour is at the exact nearest distance.
double RecallAt1(const KdForest& forest, const std::vector<float>& rows,
                 const std::vector<float>& queries, int checks) {
  const size_t n = rows.size() / kDims, nq = queries.size() / kDims;
  KdForestScratch scratch;
  int hits = 0;
  for (size_t q = 0; q < nq; ++q) {
    const float* query = &queries[q * kDims];
    float best = std::numeric_limits<float>::infinity();
    for (size_t i = 0; i < n; ++i) best = std::min(best, BruteDistance(query, &rows[i * kDims]));
    uint32_t index[2];
    float dist[2];
    EXPECT_EQ(forest.Search(query, 2, checks, &scratch, index, dist), 2);
    EXPECT_FLOAT_EQ(dist[0], BruteDistance(query, &rows[index[0] * kDims]));
    hits += dist[0] == best;
  }
  return static_cast<double>(hits) / static_cast<double>(nq);
}

TEST(KdForest, ExactSearchEqualsBruteForce) {
  std::mt19937 rng(1);
  const std::vector<float> rows = RandomRows(3000, &rng);
  const KdForest forest = BuildIncrementally(rows, 250);
  const std::vector<float> queries = RandomRows(20, &rng);
  EXPECT_EQ(RecallAt1(forest, rows, queries, -1), 1.0);
}

TEST(KdForest, RecallAgainstBruteForceOnRandomAndClusteredDescriptors) {
  std::mt19937 rng(2);
  // 80 keyframes of 250 features, added one keyframe at a time (as in the databases).
  const std::vector<float> random_rows = RandomRows(20000, &rng);
  const KdForest random_forest = BuildIncrementally(random_rows, 250);
  const std::vector<float> random_queries = NoisyCopies(random_rows, 200, 12.f, &rng);
  const double random_recall = RecallAt1(random_forest, random_rows, random_queries, 16);
  const double random_recall_64 = RecallAt1(random_forest, random_rows, random_queries, 64);

  const std::vector<float> clustered_rows = ClusteredRows(20000, 400, 15.f, &rng);
  const KdForest clustered_forest = BuildIncrementally(clustered_rows, 250);
  const std::vector<float> clustered_queries = NoisyCopies(clustered_rows, 200, 6.f, &rng);
  const double clustered_recall = RecallAt1(clustered_forest, clustered_rows, clustered_queries, 16);
  const double clustered_recall_64 =
      RecallAt1(clustered_forest, clustered_rows, clustered_queries, 64);
  std::printf("recall@1 vs brute force (default forest): random %.3f (checks 16), %.3f (64); "
              "clustered %.3f (16), %.3f (64)\n",
              random_recall, random_recall_64, clustered_recall, clustered_recall_64);
  // Random 128-d vectors are the hard case; noisy copies of a row are what matching needs.
  EXPECT_GE(random_recall, 0.75);
  EXPECT_GE(random_recall_64, random_recall);
  EXPECT_GE(clustered_recall, 0.75);
  EXPECT_GE(clustered_recall_64, clustered_recall);
}

TEST(KdForest, SameInputSameAnswers) {
  std::mt19937 rng(3);
  const std::vector<float> rows = RandomRows(6000, &rng);
  const std::vector<float> queries = RandomRows(100, &rng);
  const KdForest a = BuildIncrementally(rows, 250);
  const KdForest b = BuildIncrementally(rows, 250);
  KdForestScratch sa, sb;
  for (size_t q = 0; q < queries.size() / kDims; ++q) {
    uint32_t ia[6], ib[6];
    float da[6], db[6];
    ASSERT_EQ(a.Search(&queries[q * kDims], 6, 16, &sa, ia, da), 6);
    ASSERT_EQ(b.Search(&queries[q * kDims], 6, 16, &sb, ib, db), 6);
    for (int j = 0; j < 6; ++j) {
      EXPECT_EQ(ia[j], ib[j]);
      EXPECT_EQ(da[j], db[j]);
      if (j > 0) {
        EXPECT_LE(da[j - 1], da[j]);
      }
    }
  }
}

TEST(KdForest, DuplicatesSmallForestsAndRounding) {
  KdForestOptions options;
  options.leaf_size = 4;
  KdForest forest(kDims, options);
  KdForestScratch scratch;
  uint32_t index[8];
  float dist[8];
  const std::vector<float> row(kDims, 10.f);
  EXPECT_EQ(forest.Search(row.data(), 2, 16, &scratch, index, dist), 0);
  forest.Add(row.data(), 1);
  EXPECT_EQ(forest.Search(row.data(), 2, 16, &scratch, index, dist), 1);
  // 50 equal rows cannot be split: the leaf grows (a chain of buckets) and all are found.
  for (int i = 0; i < 49; ++i) forest.Add(row.data(), 1);
  EXPECT_EQ(forest.Search(row.data(), 8, 16, &scratch, index, dist), 8);
  for (int j = 0; j < 8; ++j) {
    EXPECT_EQ(dist[j], 0.f);
    EXPECT_EQ(index[j], static_cast<uint32_t>(j)) << "ties: lower index first";
  }
  // Values are rounded to bytes and saturated.
  std::vector<float> odd(kDims, 10.4f);
  odd[0] = 300.f;
  ASSERT_EQ(forest.Search(odd.data(), 1, -1, &scratch, index, dist), 1);
  EXPECT_EQ(dist[0], 245.f * 245.f);
}

}  // namespace
}  // namespace dslam::common
