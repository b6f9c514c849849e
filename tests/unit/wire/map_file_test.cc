// The map file of enode --save-map / --load-map: exact round trip, and clear refusals of
// truncated, corrupt, foreign and newer-version files. The journal beside it: what a node
// killed mid-run restarts from, a torn last record included.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "common/wire/keyframe_file.h"
#include "common/wire/map_file.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  const std::string d = std::string(DSLAM_BINARY_DIR) + "/test_out/map_file";
  fs::create_directories(d);
  return d;
}

SavedMap MakeMap(int keyframes) {
  SavedMap map;
  for (int i = 0; i < keyframes; ++i) {
    Keyframe kf = testing::MakeTestKeyframe(3, static_cast<uint32_t>(i), 160, 120, 50,
                                            DescriptorType::kSift, 10 + i);
    // SIFT components are integers 0..255 (what OpenCV produces).
    cv::Mat bytes;
    kf.descriptors.convertTo(bytes, CV_8U);
    bytes.convertTo(kf.descriptors, CV_32F);
    map.keyframes.push_back(std::move(kf));
  }
  map.pose_graph = testing::MakeTestPoseGraph(3, keyframes);
  map.pose_graph.revision = 7;
  return map;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         (a.empty() || cv::norm(a, b, cv::NORM_INF) == 0.0);
}

std::string ErrorOf(const std::string& path) {
  Result<SavedMap> r = ReadMapFile(path);
  return r.ok() ? std::string("(read fine)") : r.message();
}

TEST(MapFile, RoundTripIsExact) {
  const SavedMap map = MakeMap(3);
  const std::string path = Dir() + "/roundtrip.map";
  ASSERT_TRUE(WriteMapFile(map, path).ok());
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  Result<SavedMap> back = ReadMapFile(path);
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back->keyframes.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const Keyframe& a = map.keyframes[i];
    const Keyframe& b = back->keyframes[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.timestamp_s, b.timestamp_s);
    EXPECT_TRUE(a.map_from_kf.ToMatrix().isApprox(b.map_from_kf.ToMatrix(), 1e-12));
    EXPECT_EQ(a.camera.fx, b.camera.fx);
    EXPECT_TRUE(SameMat(a.image, b.image)) << "image of keyframe " << i;
    EXPECT_TRUE(SameMat(a.inv_depth, b.inv_depth)) << "inverse depth of keyframe " << i;
    EXPECT_TRUE(SameMat(a.variance, b.variance)) << "variance of keyframe " << i;
    ASSERT_EQ(a.features.size(), b.features.size());
    for (size_t k = 0; k < a.features.size(); ++k) {
      EXPECT_EQ(a.features[k].px, b.features[k].px);
      EXPECT_EQ(a.features[k].point_in_kf, b.features[k].point_in_kf);
    }
    EXPECT_EQ(a.descriptor_type, b.descriptor_type);
    EXPECT_TRUE(SameMat(a.descriptors, b.descriptors)) << "descriptors of keyframe " << i;
  }
  EXPECT_EQ(back->pose_graph.node, 3u);
  EXPECT_EQ(back->pose_graph.revision, 7u);
  ASSERT_EQ(back->pose_graph.vertices.size(), map.pose_graph.vertices.size());
  ASSERT_EQ(back->pose_graph.edges.size(), map.pose_graph.edges.size());
  for (size_t i = 0; i < map.pose_graph.edges.size(); ++i) {
    EXPECT_EQ(back->pose_graph.edges[i].from, map.pose_graph.edges[i].from);
    EXPECT_EQ(back->pose_graph.edges[i].to, map.pose_graph.edges[i].to);
    EXPECT_TRUE(back->pose_graph.edges[i].information.isApprox(map.pose_graph.edges[i].information));
  }
}

TEST(MapFile, TruncatedFilesAreRefusedAtEveryLength) {
  const std::string path = Dir() + "/whole.map";
  ASSERT_TRUE(WriteMapFile(MakeMap(2), path).ok());
  const std::string bytes = ReadAll(path);
  const std::string cut = Dir() + "/cut.map";
  // Every prefix near the header and record boundaries, and a spread of others.
  std::vector<size_t> lengths;
  for (size_t n = 1; n < 40; ++n) lengths.push_back(n);
  for (size_t n = 40; n < bytes.size(); n += bytes.size() / 97 + 1) lengths.push_back(n);
  lengths.push_back(bytes.size() - 1);
  for (size_t n : lengths) {
    WriteAll(cut, bytes.substr(0, n));
    const std::string error = ErrorOf(cut);
    EXPECT_NE(error.find("truncated"), std::string::npos) << n << " bytes: " << error;
  }
  WriteAll(cut, "");
  EXPECT_NE(ErrorOf(cut).find("not a dslam map file"), std::string::npos) << ErrorOf(cut);
}

TEST(MapFile, GarbageForeignCorruptAndNewerFilesAreRefused) {
  const std::string path = Dir() + "/ok.map";
  ASSERT_TRUE(WriteMapFile(MakeMap(2), path).ok());
  const std::string bytes = ReadAll(path);
  const std::string bad = Dir() + "/bad.map";

  std::mt19937 rng(5);
  std::string garbage(5000, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  WriteAll(bad, garbage);
  EXPECT_NE(ErrorOf(bad).find("not a dslam map file"), std::string::npos) << ErrorOf(bad);

  WriteAll(bad, "P5\n640 480\n255\n" + garbage);  // some other file
  EXPECT_NE(ErrorOf(bad).find("not a dslam map file"), std::string::npos) << ErrorOf(bad);

  ASSERT_TRUE(WriteKeyframeFile(MakeMap(1).keyframes[0], Dir() + "/one.dkf").ok());
  EXPECT_NE(ErrorOf(Dir() + "/one.dkf").find("single-keyframe file"), std::string::npos)
      << ErrorOf(Dir() + "/one.dkf");

  std::string newer = bytes;
  newer[8] = 2;  // format version 2
  WriteAll(bad, newer);
  EXPECT_NE(ErrorOf(bad).find("version 2 is newer"), std::string::npos) << ErrorOf(bad);

  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  WriteAll(bad, flipped);
  EXPECT_NE(ErrorOf(bad).find("CRC mismatch"), std::string::npos) << ErrorOf(bad);

  std::string huge = bytes;
  for (int i = 0; i < 8; ++i) huge[16 + i] = static_cast<char>(0xff);  // first record length
  WriteAll(bad, huge);
  EXPECT_NE(ErrorOf(bad).find("implausible length"), std::string::npos) << ErrorOf(bad);

  WriteAll(bad, bytes + "x");
  EXPECT_NE(ErrorOf(bad).find("unexpected bytes"), std::string::npos) << ErrorOf(bad);

  // Random garbage behind a valid header: every record is refused, nothing crashes.
  for (int trial = 0; trial < 50; ++trial) {
    std::string forged = bytes.substr(0, 16);
    const size_t n = rng() % 3000;
    for (size_t i = 0; i < n; ++i) forged.push_back(static_cast<char>(rng()));
    WriteAll(bad, forged);
    EXPECT_FALSE(ReadMapFile(bad).ok());
  }

  EXPECT_NE(ErrorOf(Dir() + "/missing.map").find("cannot open"), std::string::npos);
}

// A run's journal: keyframes and pose graphs as they came, then the process dies in the
// middle of a write. What is read back is the map file updated by every complete record.
TEST(MapJournal, MapFileUpdatedByTheJournalSurvivesATornLastRecord) {
  const std::string path = Dir() + "/journaled.map";
  fs::remove(path);
  fs::remove(MapJournalPath(path));
  const SavedMap full = MakeMap(5);
  SavedMap first = full;  // the map file: the first two keyframes
  first.keyframes.resize(2);
  first.pose_graph = testing::MakeTestPoseGraph(3, 2);
  ASSERT_TRUE(WriteMapFile(first, path).ok());

  auto journal = MapJournal::Create(MapJournalPath(path), 3);
  ASSERT_TRUE(journal.ok()) << journal.message();
  for (int i = 2; i < 5; ++i) {
    ASSERT_TRUE((*journal)->Append(full.keyframes[i]).ok());
    PoseGraph graph = testing::MakeTestPoseGraph(3, i + 1);
    graph.revision = 10 + i;
    ASSERT_TRUE((*journal)->Append(graph).ok());
  }
  const uint64_t complete = (*journal)->bytes();
  // Keyframe 3:5 is written, but the process dies inside its pose graph record.
  Keyframe extra = full.keyframes[0];
  extra.id = {3, 5};
  ASSERT_TRUE((*journal)->Append(extra).ok());
  ASSERT_TRUE((*journal)->Append(testing::MakeTestPoseGraph(3, 6)).ok());
  const uint64_t all = (*journal)->bytes();
  journal->reset();
  fs::resize_file(MapJournalPath(path), all - 100);
  EXPECT_GT(all, complete);

  std::vector<std::string> notes;
  Result<SavedMap> back = ReadMapWithJournal(path, &notes);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->pose_graph.revision, 14u);
  ASSERT_EQ(back->keyframes.size(), 5u);  // 3:5 has no pose graph after it: dropped
  const PoseGraph last = testing::MakeTestPoseGraph(3, 5);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(back->keyframes[i].id, (KeyframeId{3, static_cast<uint32_t>(i)}));
    EXPECT_TRUE(SameMat(back->keyframes[i].image, full.keyframes[i].image));
    EXPECT_TRUE(SameMat(back->keyframes[i].inv_depth, full.keyframes[i].inv_depth));
    // Poses come from the last pose graph.
    EXPECT_TRUE(back->keyframes[i].map_from_kf.ToMatrix().isApprox(last.vertices[i].map_from_kf.ToMatrix(), 1e-12));
  }
  ASSERT_GE(notes.size(), 2u);
  EXPECT_NE(notes[0].find("incomplete last record"), std::string::npos) << notes[0];

  // Only a journal (the node died before its first save): it is the map.
  fs::remove(path);
  Result<SavedMap> only = ReadMapWithJournal(path);
  ASSERT_TRUE(only.ok()) << only.message();
  EXPECT_EQ(only->keyframes.size(), 3u);  // 3:2..3:4; 3:0 and 3:1 were in the file
  // Corruption inside the journal, not at its end, is an error, not a torn tail.
  std::string bytes = ReadAll(MapJournalPath(path));
  bytes[40] ^= 0x01;
  WriteAll(MapJournalPath(path), bytes);
  Result<SavedMap> corrupt = ReadMapWithJournal(path);
  ASSERT_FALSE(corrupt.ok());
  EXPECT_NE(corrupt.message().find("corrupt journal"), std::string::npos) << corrupt.message();
  fs::remove(MapJournalPath(path));
  EXPECT_NE(ReadMapWithJournal(path).message().find("no such map file"), std::string::npos);
}

}  // namespace
}  // namespace dslam::common
