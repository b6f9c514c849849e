// The named sequences overlap like the seed's dataset: roughly 10% between different paths,
// nearly everything between a path and its rolled twin.
#include <gtest/gtest.h>

#include "render/overlap.h"

namespace dslam::tools {
namespace {

TEST(RenderOverlapTest, FractionCountsCellsSeenByBoth) {
  const std::vector<uint8_t> x = {1, 1, 1, 1, 0, 0};
  const std::vector<uint8_t> y = {0, 1, 0, 0, 1, 1};
  EXPECT_DOUBLE_EQ(OverlapFraction(x, y), 0.25);
  EXPECT_DOUBLE_EQ(OverlapFraction(y, x), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(OverlapFraction(std::vector<uint8_t>(6, 0), y), 0.0);
}

TEST(RenderOverlapTest, NamedSequencesMatchTheSeedsLayout) {
  const auto table = OverlapTable(DefaultCamera(), OverlapOptions());
  const auto& sequences = Sequences();
  ASSERT_EQ(table.size(), sequences.size());
  for (size_t i = 0; i < sequences.size(); ++i) {
    EXPECT_DOUBLE_EQ(table[i][i], 1.0);
    for (size_t j = 0; j < sequences.size(); ++j) {
      if (sequences[i].path == sequences[j].path) continue;
      // The project's layout: paths share 10-40% of what they see (A and B about a third,
      // so that two nodes meet within seconds; the seed's paths shared about 10%).
      EXPECT_GT(table[i][j], 0.10) << sequences[i].name << " in " << sequences[j].name;
      EXPECT_LT(table[i][j], 0.40) << sequences[i].name << " in " << sequences[j].name;
    }
  }
  // Index order: S01-A-0, S01-A-P20, S01-B-0, S01-B-N20, S01-C-0.
  EXPECT_GT(table[0][1], 0.9);  // what S01-A-0 saw, S01-A-P20 saw too
  EXPECT_GT(table[2][3], 0.9);
  EXPECT_GT(table[1][0], 0.75);  // the rolled view reaches a little further
  EXPECT_GT(table[3][2], 0.75);
}

TEST(RenderOverlapTest, ShortClipsSeeLess) {
  OverlapOptions clip;
  clip.duration_s = 4.0;
  const SequenceSpec a = FindSequence("S01-A-0").value();
  const auto seen_clip = SeenTableCells(a, DefaultCamera(), clip);
  const auto seen_full = SeenTableCells(a, DefaultCamera(), OverlapOptions());
  size_t n_clip = 0, n_full = 0;
  for (size_t i = 0; i < seen_full.size(); ++i) {
    n_clip += seen_clip[i];
    n_full += seen_full[i];
  }
  EXPECT_GT(n_clip, 0u);
  EXPECT_LT(n_clip, n_full);
  EXPECT_DOUBLE_EQ(OverlapFraction(seen_clip, seen_full), 1.0);
}

}  // namespace
}  // namespace dslam::tools
