// The mnode App in-process: enodes connect through MnodeLink, keyframes are stored per node,
// commands reach the enode, garbage on the port is survived, events.jsonl records it all.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/net/mnode_link.h"
#include "mnode/app.h"
#include "net_test_util.h"
#include "support/output_files.h"
#include "test_messages.h"

namespace dslam::mnode {
namespace {

using common::testing::Inbox;
using dslam::testing::ReadText;

class CountingSink : public KeyframeSink {
 public:
  void OnKeyframe(const common::KeyframePtr& kf) override { keyframes.Add(kf->id); }
  void OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& g) override {
    graphs.Add(g->node);
  }
  void OnNodeDisconnected(uint32_t node) override { gone.Add(node); }
  Inbox<common::KeyframeId> keyframes;
  Inbox<uint32_t> graphs;
  Inbox<uint32_t> gone;
};

TEST(MnodeApp, ReceivesStoresCommandsAndLogsEvents) {
  const std::string out =
      (std::filesystem::temp_directory_path() / ("mnode_app_test_" + std::to_string(getpid())))
          .string();
  std::filesystem::remove_all(out);
  CountingSink sink;
  Inbox<common::LoopClosureCommand> loops;
  Inbox<common::MergeCommand> merges;
  Inbox<bool> link_states;
  {
    AppOptions options;
    options.listen = "127.0.0.1:0";
    options.out_dir = out;
    App app(options);
    app.AddSink(&sink);
    ASSERT_TRUE(app.Start().ok());
    ASSERT_NE(app.port(), 0);

    {
      // Garbage first: the daemon must not care.
      common::testing::RawPeer junk(app.port());
      junk.SendBytes(std::string("\xff\xff\xff\xff", 4) + "GET / HTTP/1.0\r\n\r\n");
      EXPECT_TRUE(junk.WaitClosed());
    }

    common::MnodeLink link1, link2;
    common::MnodeLink::Handlers handlers;
    handlers.on_loop_closure = [&](common::LoopClosureCommand c) { loops.Add(c); };
    handlers.on_merge = [&](common::MergeCommand m) { merges.Add(m); };
    handlers.on_link_state = [&](bool up) { link_states.Add(up); };
    ASSERT_TRUE(link1.Start("127.0.0.1", app.port(), 1, "127.0.0.1:6001", handlers).ok());
    ASSERT_TRUE(link2.Start("127.0.0.1", app.port(), 2, "127.0.0.1:6002", {}).ok());
    for (uint32_t i = 0; i < 3; ++i)
      ASSERT_TRUE(link1.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 160, 120, 10)));
    ASSERT_TRUE(link2.SendKeyframe(common::testing::MakeTestKeyframe(2, 0, 160, 120, 10)));
    ASSERT_TRUE(link1.SendPoseGraph(common::testing::MakeTestPoseGraph(1, 3)));
    ASSERT_TRUE(sink.keyframes.WaitForCount(4));
    ASSERT_TRUE(sink.graphs.WaitForCount(1));
    EXPECT_EQ(app.store().KeyframeCount(1), 3u);
    EXPECT_EQ(app.store().KeyframeCount(2), 1u);
    ASSERT_NE(app.store().PoseGraph(1), nullptr);
    EXPECT_EQ(app.store().PoseGraph(1)->vertices.size(), 3u);

    ASSERT_TRUE(link_states.WaitForCount(1));
    ASSERT_TRUE(app.SendLoopClosure(1, common::testing::MakeTestLoopClosure(1)).ok());
    ASSERT_TRUE(app.SendMerge(1, common::testing::MakeTestMerge(2)).ok());
    ASSERT_TRUE(loops.WaitForCount(1));
    ASSERT_TRUE(merges.WaitForCount(1));
    EXPECT_FALSE(app.SendMerge(9, common::testing::MakeTestMerge(2)).ok());  // not connected

    link2.Stop();
    ASSERT_TRUE(sink.gone.WaitForCount(1));
    EXPECT_EQ(sink.gone.Items()[0], 2u);
    link1.Stop();
    app.Stop();
  }
  const std::string events = ReadText(out + "/events.jsonl");
  EXPECT_NE(events.find("\"event\": \"node_connected\", \"node\": 1"), std::string::npos) << events;
  EXPECT_NE(events.find("\"event\": \"node_connected\", \"node\": 2"), std::string::npos);
  EXPECT_NE(events.find("\"event\": \"node_disconnected\", \"node\": 2"), std::string::npos);
  // Test keyframes carry no features: no overlap decisions are logged.
  EXPECT_EQ(events.find("\"event\": \"merge\""), std::string::npos);
  EXPECT_NE(events.find("mnode_stopped"), std::string::npos);
  std::filesystem::remove_all(out);
}

TEST(MnodeApp, RejectsBadOptions) {
  AppOptions options;
  options.listen = "nope";
  EXPECT_FALSE(App(options).Start().ok());
  options.listen = "127.0.0.1:0";
  options.node_id = 0;
  EXPECT_FALSE(options.Check().ok());
  options = AppOptions();
  EXPECT_TRUE(options.Check().ok());
  options.young_fallback = 0.5;  // young overlaps would merge below the threshold itself
  EXPECT_FALSE(options.Check().ok());
}

}  // namespace
}  // namespace dslam::mnode
