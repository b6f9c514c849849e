// The overlap module under overload (docs/backend.md, "Fleet scale"): per-node queues are
// bounded, the oldest pending query is shed (its keyframe still joins the database), the
// count is in the stats and the event log, and nodes are served in turn.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "common/features/keyframe_match.h"
#include "mnode/overlap_module.h"
#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"
#include "support/output_files.h"
#include "support/rendered_keyframe.h"

namespace dslam::mnode {
namespace {

class NoChannel : public CommandChannel {
 public:
  common::Status SendLoopClosure(uint32_t, const common::LoopClosureCommand&) override {
    return common::Status::Ok();
  }
  common::Status SendMerge(uint32_t, const common::MergeCommand&) override {
    return common::Status::Ok();
  }
};

common::KeyframePtr Keyframe(uint32_t node, uint32_t local) {
  auto kf = std::make_shared<common::Keyframe>();
  kf->id = {node, local};
  kf->timestamp_s = local;
  return kf;  // no features: stored, finds nothing
}

TEST(OverlapShedding, BoundedPerNodeQueueShedsTheOldestAndCountsIt) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("overlap_shedding_" + std::to_string(getpid())))
          .string();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  EventLog log;
  ASSERT_TRUE(log.Open(dir + "/events.jsonl").ok());
  NoChannel channel;
  OverlapModuleOptions options;
  options.pending_per_node = 3;
  OverlapModule module(options, &channel, &log);
  // Not started yet: everything waits, as when matching falls behind.
  for (uint32_t i = 0; i < 10; ++i) module.OnKeyframe(Keyframe(1, i));
  for (uint32_t i = 0; i < 2; ++i) module.OnKeyframe(Keyframe(2, i));
  OverlapModuleStats before = module.stats();
  EXPECT_EQ(before.pending, 5u);  // 3 of node 1 (the newest), 2 of node 2
  EXPECT_EQ(before.pending_max, 5u);
  module.Start();
  module.Stop();
  const OverlapModuleStats stats = module.stats();
  EXPECT_EQ(stats.shed, 7u);
  EXPECT_EQ(stats.shed_per_node.at(1), 7u);
  EXPECT_EQ(stats.shed_per_node.count(2), 0u);
  EXPECT_EQ(stats.keyframes, 5u);  // decided: node 1's three newest and node 2's two
  EXPECT_EQ(stats.pending, 0u);
  EXPECT_GE(stats.decision_ms_max, stats.decision_ms_median);
  const std::string events = dslam::testing::ReadText(dir + "/events.jsonl");
  EXPECT_NE(events.find("\"event\": \"queries_shed\""), std::string::npos);
  EXPECT_NE(events.find("\"keyframe\": \"1:0\""), std::string::npos);  // the oldest went first
  std::filesystem::remove_all(dir);
}

TEST(OverlapShedding, QueriesThatWaitedTooLongAreShed) {
  NoChannel channel;
  OverlapModuleOptions options;
  options.pending_per_node = 0;
  options.max_wait_ms = 20;
  OverlapModule module(options, &channel, nullptr);
  for (uint32_t i = 0; i < 4; ++i) module.OnKeyframe(Keyframe(5, i));
  std::this_thread::sleep_for(std::chrono::milliseconds(60));  // matching "fell behind"
  module.Start();
  module.Stop();
  EXPECT_EQ(module.stats().shed, 4u);
  EXPECT_EQ(module.stats().keyframes, 0u);
}

TEST(OverlapShedding, UnboundedWhenZero) {
  NoChannel channel;
  OverlapModuleOptions options;
  options.pending_per_node = 0;
  OverlapModule module(options, &channel, nullptr);
  for (uint32_t i = 0; i < 50; ++i) module.OnKeyframe(Keyframe(3, i));
  module.Start();
  module.Stop();
  EXPECT_EQ(module.stats().shed, 0u);
  EXPECT_EQ(module.stats().keyframes, 50u);
}

// What the mnode keeps of a keyframe: no image, small depth maps, the same feature sigmas.
TEST(OverlapMemory, MatchingCopyKeepsWhatMatchingNeedsAndLittleElse) {
  const common::PinholeCamera camera = tools::DefaultCamera(640, 480);
  auto scene = tools::BuildScene({});
  ASSERT_TRUE(scene.ok());
  auto path = tools::FindSequence("S01-A-0");
  ASSERT_TRUE(path.ok());
  tools::Rasteriser rasteriser(&*scene, camera);
  auto full = std::make_shared<const common::Keyframe>(dslam::testing::RenderedKeyframe(
      rasteriser, camera, tools::WorldFromCam(*path, 2.0), {1, 4}));
  ASSERT_GT(full->features.size(), 50u);
  const common::KeyframePtr slim = OverlapModule::MatchingCopy(full);
  EXPECT_TRUE(slim->image.empty());
  EXPECT_EQ(slim->id, full->id);
  EXPECT_EQ(slim->features.size(), full->features.size());
  EXPECT_EQ(slim->descriptors.data, full->descriptors.data);  // shared
  EXPECT_LE(slim->inv_depth.total() * 4, full->inv_depth.total());
  for (size_t i = 0; i < full->features.size(); ++i)
    EXPECT_NEAR(common::FeatureDepthSigma(*slim, static_cast<int>(i)),
                common::FeatureDepthSigma(*full, static_cast<int>(i)), 1e-6);
}

}  // namespace
}  // namespace dslam::mnode
