// The mnode's live status on real state: two enodes connected through MnodeLink, keyframes
// stored, traffic counted; the JSON writer and --status-file (rewritten while running).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "common/net/mnode_link.h"
#include "mnode/app.h"
#include "support/output_files.h"
#include "test_messages.h"

namespace dslam::mnode {
namespace {

using dslam::testing::ReadText;

// Polls the app's status until `done` holds (or ~10 s pass).
template <typename Pred>
MnodeStatus WaitForStatus(const App& app, Pred done) {
  MnodeStatus s = app.CurrentStatus();
  for (int i = 0; i < 200 && !done(s); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    s = app.CurrentStatus();
  }
  return s;
}

TEST(MnodeStatus, ReportsNodesKeyframesAndTrafficOfALiveMnode) {
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("mnode_status_test_" + std::to_string(getpid())))
                              .string();
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  const std::string status_file = out + "/status.json";
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = out;
  options.status_file = status_file;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  // Written once at start, before any node.
  ASSERT_TRUE(std::filesystem::exists(status_file));
  EXPECT_NE(ReadText(status_file).find("\"nodes\": []"), std::string::npos) << ReadText(status_file);

  common::MnodeLink link1, link2;
  ASSERT_TRUE(link1.Start("127.0.0.1", app.port(), 1, "127.0.0.1:6001", {}).ok());
  ASSERT_TRUE(link2.Start("127.0.0.1", app.port(), 2, "127.0.0.1:6002", {}).ok());
  for (uint32_t i = 0; i < 3; ++i)
    ASSERT_TRUE(link1.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 160, 120, 10)));
  ASSERT_TRUE(link2.SendKeyframe(common::testing::MakeTestKeyframe(2, 0, 160, 120, 10)));

  const MnodeStatus s = WaitForStatus(app, [](const MnodeStatus& s) {
    return s.nodes.size() == 2 && s.nodes[0].keyframes == 3 && s.nodes[1].keyframes == 1 &&
           s.keyframes_matched == 4;
  });
  ASSERT_EQ(s.nodes.size(), 2u);
  EXPECT_EQ(s.nodes[0].node, 1u);
  EXPECT_EQ(s.nodes[1].node, 2u);
  EXPECT_TRUE(s.nodes[0].connected);
  EXPECT_TRUE(s.nodes[1].connected);
  EXPECT_EQ(s.nodes[0].keyframes, 3u);
  EXPECT_EQ(s.nodes[1].keyframes, 1u);
  EXPECT_EQ(s.keyframes_matched, 4u);
  // Three 160x120 keyframes are more bytes than one.
  EXPECT_GT(s.nodes[0].bytes_received, s.nodes[1].bytes_received);
  EXPECT_GT(s.nodes[1].bytes_received, 1000u);
  EXPECT_EQ(s.merges_issued, 0);
  EXPECT_EQ(s.listen, "127.0.0.1:" + std::to_string(app.port()));

  const std::string json = StatusJson(s);
  EXPECT_NE(json.find("{\"node\": 1, \"connected\": true, \"keyframes\": 3, \"bytes_received\": " +
                      std::to_string(s.nodes[0].bytes_received)),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"merge_threshold\": 120"), std::string::npos) << json;
  const std::string text = StatusText(s);
  EXPECT_NE(text.find("enode 1"), std::string::npos) << text;
  EXPECT_NE(text.find("3 keyframes"), std::string::npos) << text;

  // The reporter rewrites the file every second: it soon shows both nodes.
  std::string file;
  for (int i = 0; i < 60; ++i) {
    file = ReadText(status_file);
    if (file.find("\"keyframes\": 3") != std::string::npos &&
        file.find("\"node\": 2") != std::string::npos)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_NE(file.find("\"keyframes\": 3"), std::string::npos) << file;
  EXPECT_NE(file.find("\"node\": 2"), std::string::npos) << file;
  EXPECT_FALSE(std::filesystem::exists(status_file + ".tmp"));

  // A node that leaves stays listed, offline, with its keyframes and bytes.
  link2.Stop();
  const MnodeStatus after = WaitForStatus(
      app, [](const MnodeStatus& s) { return s.nodes.size() == 2 && !s.nodes[1].connected; });
  ASSERT_EQ(after.nodes.size(), 2u);
  EXPECT_FALSE(after.nodes[1].connected);
  EXPECT_EQ(after.nodes[1].keyframes, 1u);
  EXPECT_GE(after.nodes[1].bytes_received, s.nodes[1].bytes_received);
  link1.Stop();
  app.Stop();
  std::filesystem::remove_all(out);
}

TEST(MnodeStatus, FusionEdgesAndAnUnwritableFile) {
  MnodeStatus s;
  s.merge_threshold = 120;
  s.edges.push_back({1, 2, 140, true});
  const std::string json = StatusJson(s);
  EXPECT_NE(json.find("{\"a\": 1, \"b\": 2, \"weight\": 140, \"merged\": true}"), std::string::npos)
      << json;
  EXPECT_NE(StatusText(s).find("1-2 c=140 merged"), std::string::npos) << StatusText(s);
  // A merge that has learnt from later pairs says how far it turned since its decision.
  s.edges.push_back({1, 3, 200, true, 0.4});
  EXPECT_NE(StatusJson(s).find("\"weight\": 200, \"merged\": true, \"moved_deg\": 0.4}"), std::string::npos)
      << StatusJson(s);
  EXPECT_NE(StatusText(s).find("1-3 c=200 merged (moved 0.40 deg)"), std::string::npos) << StatusText(s);
  const common::Status bad = WriteStatusFile(s, "/nonexistent-dir/status.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("/nonexistent-dir/status.json"), std::string::npos);
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = (std::filesystem::temp_directory_path() /
                     ("mnode_status_bad_" + std::to_string(getpid())))
                        .string();
  options.status_file = "/nonexistent-dir/status.json";
  App app(options);
  const common::Status started = app.Start();
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.message().find("--status-file"), std::string::npos) << started.message();
  std::filesystem::remove_all(options.out_dir);
}

}  // namespace
}  // namespace dslam::mnode
