// The one union-find (common/core/union_find.h) the fusion graph, the command planner and
// the fleet score share.
#include "common/core/union_find.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace dslam::common {
namespace {

TEST(UnionFind, UnknownIdsAreGroupsOfTheirOwn) {
  UnionFind<uint32_t> u;
  EXPECT_EQ(u.Find(7), 7u);
  EXPECT_FALSE(u.Same(7, 8));
  EXPECT_TRUE(u.Same(9, 9));
}

TEST(UnionFind, JoinKeepsTheSecondRootAndIsTransitive) {
  UnionFind<uint32_t> u;
  EXPECT_TRUE(u.Join(3, 1));
  EXPECT_EQ(u.Find(3), 1u);
  EXPECT_TRUE(u.Join(5, 4));
  EXPECT_TRUE(u.Join(4, 3));  // {5, 4} joins {3, 1}: the root is 1
  for (uint32_t id : {1u, 3u, 4u, 5u}) EXPECT_EQ(u.Find(id), 1u) << id;
  EXPECT_FALSE(u.Join(5, 3));  // one group already
  EXPECT_FALSE(u.Same(5, 2));
}

// Against a brute-force labelling: random joins over 200 ids, every pair compared.
TEST(UnionFind, MatchesBruteForceLabels) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<uint32_t> pick(0, 199);
  UnionFind<uint32_t> u;
  std::vector<uint32_t> label(200);
  for (uint32_t i = 0; i < 200; ++i) label[i] = i;
  for (int step = 0; step < 150; ++step) {
    const uint32_t a = pick(rng), b = pick(rng);
    const bool was_one = label[a] == label[b];
    EXPECT_EQ(u.Join(a, b), !was_one);
    const uint32_t from = label[a], to = label[b];
    for (uint32_t& l : label)
      if (l == from) l = to;
  }
  for (uint32_t a = 0; a < 200; ++a)
    for (uint32_t b = 0; b < 200; ++b) ASSERT_EQ(u.Same(a, b), label[a] == label[b]) << a << " " << b;
}

}  // namespace
}  // namespace dslam::common
