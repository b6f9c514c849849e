// The helpers every dslam file format shares (common/core/file_format.h) and the one
// percentile (common/core/percentile.h).
#include "common/core/file_format.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/core/percentile.h"
#include "support/test_dir.h"

namespace dslam::common {
namespace {

namespace fs = std::filesystem;

std::string Dir() { return dslam::testing::TestDir("file_format"); }

TEST(FileFormat, LittleEndianRoundTrip) {
  std::string bytes;
  AppendLe(0x0102030405060708ull, 8, &bytes);
  AppendLe(0xabcd, 2, &bytes);
  ASSERT_EQ(bytes.size(), 10u);
  EXPECT_EQ(bytes[0], '\x08');
  EXPECT_EQ(ReadLe(bytes.data(), 8), 0x0102030405060708ull);
  EXPECT_EQ(ReadLe(bytes.data() + 8, 2), 0xabcdu);
}

TEST(FileFormat, MagicMatch) {
  EXPECT_EQ(MatchMagic("DSLAMMAP....", "DSLAMMAP"), MagicMatch::kYes);
  EXPECT_EQ(MatchMagic("DSLA", "DSLAMMAP"), MagicMatch::kTruncated);
  EXPECT_EQ(MatchMagic("", "DSLAMMAP"), MagicMatch::kNo);
  EXPECT_EQ(MatchMagic("DSLAMKF1", "DSLAMMAP"), MagicMatch::kNo);
}

TEST(FileFormat, AtomicFileReplacesOnlyOnCommit) {
  const std::string path = Dir() + "/a.bin";
  ASSERT_TRUE(WriteFileAtomically(path, "old").ok());
  {
    auto file = AtomicFile::Create(path);
    ASSERT_TRUE(file.ok());
    ASSERT_TRUE(file->Write("new, never committed").ok());
  }
  EXPECT_EQ(*ReadWholeFile(path), "old");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  auto file = AtomicFile::Create(path);
  ASSERT_TRUE(file.ok());
  ASSERT_TRUE(file->Write("new").ok());
  ASSERT_TRUE(file->Write(", in two writes").ok());
  ASSERT_TRUE(file->Commit().ok());
  EXPECT_EQ(*ReadWholeFile(path), "new, in two writes");
  ASSERT_TRUE(TruncateDurably(path, 3).ok());
  EXPECT_EQ(*ReadWholeFile(path), "new");
  EXPECT_FALSE(ReadWholeFile(Dir() + "/missing").ok());
  EXPECT_FALSE(WriteFileAtomically(Dir() + "/no/such/dir/file", "x").ok());
}

TEST(Percentile, NearestRankOnTheSortedSample) {
  EXPECT_EQ(Percentile(std::vector<double>{}, 0.5), 0.0);
  const std::vector<double> v = {9, 1, 8, 2, 7, 3, 6, 4, 5};  // 1..9
  EXPECT_EQ(Percentile(v, 0.0), 1.0);
  EXPECT_EQ(Percentile(v, 0.5), 5.0);
  EXPECT_EQ(Percentile(v, 0.95), 9.0);  // 0.95 * 8 = 7.6 -> rank 8
  EXPECT_EQ(Percentile(v, 0.9), 8.0);   // 7.2 -> rank 7
  EXPECT_EQ(Percentile(v, 1.0), 9.0);
  EXPECT_EQ(Percentile(std::vector<float>{2.f, 1.f}, 2.0), 2.f);  // q clamped
}

}  // namespace
}  // namespace dslam::common
