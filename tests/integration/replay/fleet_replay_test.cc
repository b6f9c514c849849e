// dslam-replay end to end, in one process: a "recording" (an mnode state dir written by
// StateStore) of two streams in two places, replayed as three agents to a real mnode App
// over TCP; the agents that share a place are merged, with the transform the applied
// start transforms predict, and the others are not.
#include "replay/fleet_replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/io/trajectory_io.h"
#include "experiment/collab_run.h"
#include "mnode/app.h"
#include "mnode/state/state_store.h"
#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"
#include "support/output_files.h"
#include "support/rendered_keyframe.h"

namespace dslam::tools {
namespace {
namespace fs = std::filesystem;

// Stream `node`: 8 keyframes along path A of the scene with `seed`, posed in its world.
void Record(mnode::StateStore* store, uint32_t node, uint64_t seed, const std::string& gt_path) {
  const common::PinholeCamera camera = DefaultCamera(640, 480);
  SceneOptions scene_options;
  scene_options.seed = seed;
  auto scene = BuildScene(scene_options);
  ASSERT_TRUE(scene.ok()) << scene.message();
  auto path = FindSequence("S01-A-0");
  ASSERT_TRUE(path.ok());
  Rasteriser rasteriser(&*scene, camera);
  common::Trajectory truth;
  for (uint32_t i = 0; i < 8; ++i) {
    const double t = 1.0 + 0.3 * i;
    auto kf = std::make_shared<common::Keyframe>(
        dslam::testing::RenderedKeyframe(rasteriser, camera, WorldFromCam(*path, t), {node, i}));
    kf->timestamp_s = t;
    truth.push_back({t, WorldFromCam(*path, t)});
    store->OnKeyframe(kf);
  }
  ASSERT_TRUE(common::WriteTumTrajectory(truth, gt_path).ok());
}

TEST(FleetReplay, AgentsSharingAPlaceMergeWithTheTransformTheStartTransformsPredict) {
  const std::string dir =
      (fs::temp_directory_path() / ("fleet_replay_" + std::to_string(getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    mnode::StateStore recording;
    ASSERT_TRUE(recording.Open(dir + "/streams").ok());
    Record(&recording, 1, 1, dir + "/gt1.txt");
    Record(&recording, 2, 77, dir + "/gt2.txt");  // another scene: shares nothing with 1
  }
  std::ofstream(dir + "/streams/streams.txt")
      << "# node place groundtruth\n1 here ../gt1.txt\n2 there ../gt2.txt\n";
  auto streams = LoadStreams(dir + "/streams");
  ASSERT_TRUE(streams.ok()) << streams.message();
  ASSERT_EQ(streams->size(), 2u);
  EXPECT_EQ((*streams)[0].keyframes.size(), 8u);
  EXPECT_EQ((*streams)[1].truth.size(), 8u);

  mnode::AppOptions mnode;
  mnode.listen = "127.0.0.1:0";
  mnode.out_dir = dir + "/mnode";
  mnode.status_file = dir + "/status.json";
  mnode::App app(mnode);
  ASSERT_TRUE(app.Start().ok());

  FleetPlanOptions plan;
  plan.agents = 3;  // 101 and 103 replay stream 1 (103 from its 4th keyframe on), 102 stream 2
  auto agents = PlanFleet(plan, *streams);
  ASSERT_TRUE(agents.ok());
  EXPECT_EQ((*agents)[2].start, 4u);
  ReplayOptions o;
  o.mnode = "127.0.0.1:" + std::to_string(app.port());
  o.rate_kf_s = 10;
  o.status_file = mnode.status_file;
  o.mnode_pid = getpid();
  o.events_file = app.events_path();
  o.out_dir = dir + "/out";
  o.drain_timeout_s = 60;
  o.settle_s = 2;
  auto result = RunReplay(o, *streams, *agents);
  ASSERT_TRUE(result.ok()) << result.message();
  EXPECT_TRUE(result->drained);
  EXPECT_EQ(result->keyframes_sent, 24u);
  app.Stop();

  const std::string fleet = dslam::testing::ReadText(o.out_dir + "/fleet.json");
  EXPECT_EQ(JsonNumber(fleet, "agents"), 3.0);
  EXPECT_EQ(JsonNumber(fleet, "keyframes"), 24.0);
  EXPECT_EQ(JsonNumber(fleet, "keyframes_decided"), 24.0);
  EXPECT_EQ(JsonNumber(fleet, "expected_pairs"), 1.0);
  EXPECT_EQ(JsonNumber(fleet, "merged_pairs"), 1.0) << fleet;
  EXPECT_EQ(JsonNumber(fleet, "wrong_merges"), 0.0);
  EXPECT_EQ(JsonNumber(fleet, "shed_queries"), 0.0);
  EXPECT_GT(JsonNumber(fleet, "decision_latency_max_ms").value_or(0), 0.0);
  EXPECT_GT(JsonNumber(fleet, "mnode_rss_mb").value_or(0), 0.0);
  // The merge itself, mapped back through the start transforms, is about the identity
  // (both recordings of place "here" are the same world).
  auto merges = ReadMergeEvents(app.events_path());
  ASSERT_TRUE(merges.ok());
  ASSERT_EQ(merges->size(), 1u);
  const MergeEvent& m = merges->front();
  const auto& A = *agents;
  const AgentPlan& a = m.node_a == 101 ? A[0] : A[2];
  const AgentPlan& b = m.node_b == 101 ? A[0] : A[2];
  ASSERT_NE(m.node_a, m.node_b);
  const common::Sim3d recorded =
      a.map_from_recorded.Inverse() * m.map_a_from_map_b * b.map_from_recorded;
  EXPECT_LT(recorded.translation.norm(), 0.02);
  EXPECT_LT(common::RotationAngle(recorded.rotation) * 180 / M_PI, 1.0);
  EXPECT_NEAR(recorded.scale, 1.0, 0.02);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dslam::tools
