// enode restart: a run saves its map (--save-map), a later run of the same node loads it
// (--load-map), relocalises into it and continues it. Rendered S01-A-0: the first run sees
// [0, 10) s, the second [24.5, 32) s, which starts 15 cm from where the first ended, at a
// place the first run mapped in its first seconds. The second run's frames must come out in
// the first run's frame: one Sim(3) aligns both runs' frames to the ground truth.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "common/geometry/umeyama.h"
#include "common/io/trajectory_io.h"
#include "common/wire/map_file.h"
#include "enode/app.h"
#include "support/rendered_sequence.h"
#include "support/output_files.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

const std::string kRoot = std::string(DSLAM_BINARY_DIR) + "/test_out/map_store";
constexpr int kNode = 4;

// S01-A-0, 32 s at 15 fps (shared with the other tests that replay it).
std::string Rendered() { return testing::RenderedSequence("S01-A-0", 32.0, 15.0); }

using dslam::testing::JsonInt;

AppOptions Options(const std::string& out, int first, int last) {
  AppOptions o;
  o.dataset = Rendered();
  o.format = "tum";
  o.calib = Rendered() + "/camera.yaml";
  o.out = out;
  o.first = first;
  o.last = last;
  o.node_id = kNode;
  return o;
}

struct Matched {
  std::vector<Eigen::Vector3d> est, gt;
  double length = 0.0;  // ground-truth path length of the matched frames
};

// Appends the frames of `frames_tum` that have ground truth.
void Match(const std::string& frames_tum, const common::Trajectory& gt, Matched* m, int* count) {
  auto est = common::ReadTumTrajectory(frames_tum);
  ASSERT_TRUE(est.ok()) << est.message();
  *count = 0;
  for (const common::StampedPose& e : *est)
    for (const common::StampedPose& g : gt)
      if (std::abs(g.timestamp_s - e.timestamp_s) < 1e-3) {
        if (*count > 0) m->length += (g.world_from_cam.translation - m->gt.back()).norm();
        m->est.push_back(e.world_from_cam.translation);
        m->gt.push_back(g.world_from_cam.translation);
        ++*count;
        break;
      }
}

// Frames [0, 150) are t < 10 s, [367, 480) t >= 24.5 s (as in relocalisation_test.cc).
constexpr int kFirstRunLast = 149;
constexpr int kSecondRunFirst = 367;

TEST(MapStoreTest, RestartedNodeRelocalisesIntoItsSavedMapAndContinuesIt) {
  const std::string map1 = kRoot + "/run1.map", map2 = kRoot + "/run2.map";
  fs::create_directories(kRoot);
  fs::remove(map1);
  fs::remove(map2);
  AppOptions first = Options(kRoot + "/run1", 0, kFirstRunLast);
  first.save_map = map1;
  ASSERT_EQ(RunApp(first), kExitOk);
  auto saved = common::ReadMapFile(map1);
  ASSERT_TRUE(saved.ok()) << saved.message();
  const int first_keyframes = JsonInt(first.out + "/stats.json", "keyframes");
  ASSERT_EQ(static_cast<int>(saved->keyframes.size()), first_keyframes);
  uint32_t next_local = 0;
  for (const common::Keyframe& kf : saved->keyframes) {
    EXPECT_EQ(kf.id.node, static_cast<uint32_t>(kNode));
    EXPECT_FALSE(kf.features.empty());
    next_local = std::max(next_local, kf.id.local + 1);
  }

  AppOptions second = Options(kRoot + "/run2", kSecondRunFirst, -1);
  second.load_map = map1;
  second.save_map = map2;
  ASSERT_EQ(RunApp(second), kExitOk);
  const std::string stats = second.out + "/stats.json";
  EXPECT_GE(JsonInt(stats, "relocalisations"), 1);
  EXPECT_EQ(JsonInt(stats, "loaded_keyframes"), first_keyframes);

  // The second map: the loaded keyframes, then new ones numbered on from them, linked to
  // the loaded ones by at least one pose-graph edge (the relocalisation's).
  auto continued = common::ReadMapFile(map2);
  ASSERT_TRUE(continued.ok()) << continued.message();
  std::set<uint32_t> old_ids, new_ids;
  for (const common::Keyframe& kf : saved->keyframes) old_ids.insert(kf.id.local);
  for (const common::Keyframe& kf : continued->keyframes)
    if (!old_ids.count(kf.id.local)) new_ids.insert(kf.id.local);
  EXPECT_EQ(continued->keyframes.size(), old_ids.size() + new_ids.size());
  ASSERT_FALSE(new_ids.empty());
  EXPECT_EQ(*new_ids.begin(), next_local);
  int bridges = 0;
  for (const common::PoseGraphEdge& e : continued->pose_graph.edges)
    if (old_ids.count(e.from.local) != old_ids.count(e.to.local)) ++bridges;
  EXPECT_GE(bridges, 1);

  // One Sim(3) for the frames of both runs.
  auto gt = common::ReadTumTrajectory(Rendered() + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok());
  Matched m;
  int n1 = 0, n2 = 0;
  Match(first.out + "/frames.tum", *gt, &m, &n1);
  const double length1 = m.length;
  Match(second.out + "/frames.tum", *gt, &m, &n2);
  ASSERT_GT(n1, 0);
  ASSERT_GT(n2, 0);
  // Match() adds the jump between the runs to the length; the path is the two parts.
  const double length = length1 + (m.length - length1 - (m.gt[n1] - m.gt[n1 - 1]).norm());
  EXPECT_GE(n1, kFirstRunLast + 1 - 2);
  EXPECT_GE(n2, 480 - kSecondRunFirst - 2);
  const auto a = common::AlignUmeyama(m.est, m.gt, /*estimate_scale=*/true);
  ASSERT_TRUE(a.ok());
  double sum = 0.0, sum2 = 0.0;
  for (size_t i = 0; i < m.est.size(); ++i) {
    const double e2 = (*a * m.est[i] - m.gt[i]).squaredNorm();
    sum += e2;
    if (static_cast<int>(i) >= n1) sum2 += e2;
  }
  const double rmse = std::sqrt(sum / m.est.size());
  const double rmse2 = std::sqrt(sum2 / n2);
  std::printf("run 1: %d frames, %d keyframes; run 2: %d frames, %d new keyframes (from %u), "
              "%d relocalisations; combined ATE %.3f mm over %.3f m (%.3f %%), second run alone "
              "in that alignment %.3f mm\n",
              n1, first_keyframes, n2, static_cast<int>(new_ids.size()), next_local,
              JsonInt(stats, "relocalisations"), 1e3 * rmse, length, 100 * rmse / length,
              1e3 * rmse2);
  EXPECT_LT(rmse, 0.005 * length) << "ATE " << rmse << " m over " << length << " m";
}

TEST(MapStoreTest, BadMapFilesAndWrongNodeAreRefusedAtStart) {
  fs::create_directories(kRoot);
  const std::string garbage = kRoot + "/garbage.map";
  std::ofstream(garbage) << "this is not a map";
  AppOptions o = Options(kRoot + "/refused", 0, 20);
  o.load_map = garbage;
  EXPECT_EQ(RunApp(o), kExitError);
  o.load_map = kRoot + "/does_not_exist.map";
  EXPECT_EQ(RunApp(o), kExitError);
  o.load_map.clear();
  o.save_map = kRoot + "/x.map";
  o.node_id = 0;  // map files need a node id
  EXPECT_EQ(RunApp(o), kExitError);
  // A valid map of another node.
  common::SavedMap other;
  other.pose_graph.node = kNode + 1;
  ASSERT_TRUE(common::WriteMapFile(other, kRoot + "/other.map").ok());
  o = Options(kRoot + "/refused", 0, 20);
  o.load_map = kRoot + "/other.map";
  EXPECT_EQ(RunApp(o), kExitError);
}

}  // namespace
}  // namespace dslam::enode
