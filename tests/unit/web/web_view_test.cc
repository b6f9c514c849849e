// The web view's pure parts: maps laid out in panels (merged maps in one frame), the view's
// JSON, and the event log followed line by line as it grows.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/map/keyframe_id.h"
#include "mnode/http/event_tail.h"
#include "mnode/http/view_state.h"
#include "mnode/http/web_page.h"

namespace dslam::mnode {
namespace {

// Node 1 and node 2 walk the same line in the world; node 2's map is scaled and shifted.
MnodeView TwoNodesOnOneLine(const common::Sim3d& map2_from_map1) {
  MnodeView view;
  for (uint32_t i = 0; i < 5; ++i) {
    const Eigen::Vector3d p(0.2 * i, 0.05 * i * i, 0.01 * i);
    view.keyframes[1].push_back({1, i, 0.1 * i, p});
    view.keyframes[2].push_back({2, i, 0.1 * i, map2_from_map1 * p});
  }
  return view;
}

TEST(WebView, UnmergedMapsHaveTheirOwnPanels) {
  MnodeView view = TwoNodesOnOneLine(common::Sim3d());
  view.keyframes[1].push_back({common::SubmapId(1, 1), 0, 1.0, Eigen::Vector3d::Zero()});
  const std::vector<ViewPanel> panels = LayoutPanels(view);
  ASSERT_EQ(panels.size(), 3u);  // 1, 2 and node 1's second sub-map
  EXPECT_EQ(panels[0].maps, std::vector<uint32_t>{1});
  EXPECT_EQ(panels[1].maps, std::vector<uint32_t>{2});
  EXPECT_EQ(panels[2].maps, std::vector<uint32_t>{common::SubmapId(1, 1)});
  EXPECT_FALSE(panels[0].merged);
  EXPECT_EQ(panels[0].points.size(), 5u);
}

TEST(WebView, MergedMapsShareTheLowestNodesFrame) {
  const common::Sim3d map2_from_map1(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(1, -2, 0.5), 2.5);
  MnodeView view = TwoNodesOnOneLine(map2_from_map1);
  view.merges.push_back({3.0, 1, 2, map2_from_map1.Inverse()});  // map_1_from_map_2
  const std::vector<ViewPanel> panels = LayoutPanels(view);
  ASSERT_EQ(panels.size(), 1u);
  EXPECT_TRUE(panels[0].merged);
  EXPECT_EQ(panels[0].maps, (std::vector<uint32_t>{1, 2}));
  ASSERT_EQ(panels[0].points.size(), 10u);
  // Node 2's keyframes land on node 1's: the same places, seen from above.
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(panels[0].points[i].x, panels[0].points[5 + i].x, 1e-9);
    EXPECT_NEAR(panels[0].points[i].y, panels[0].points[5 + i].y, 1e-9);
    EXPECT_EQ(panels[0].points[5 + i].node, 2u);
  }
  // The line is spread along the panel's first axis.
  EXPECT_GT(std::abs(panels[0].points[4].x - panels[0].points[0].x), 0.7);
}

TEST(WebView, JsonHasNodesEdgesMergesPanelsAndEvents) {
  MnodeView view = TwoNodesOnOneLine(common::Sim3d());
  view.status.listen = "127.0.0.1:5555";
  view.status.nodes = {{1, true, 5, 1000, 3}, {2, false, 5, 2000, 3}};
  view.status.edges = {{1, 2, 130, true}};
  view.merges.push_back({2.5, 1, 2, common::Sim3d()});
  view.activity[1] = {512.0, 0.5};
  view.events = {"{\"t\": 1, \"event\": \"merge\"}"};
  const std::string json = ViewJson(view);
  EXPECT_NE(
      json.find(
          "{\"node\": 1, \"connected\": true, \"keyframes\": 5, \"bytes_received\": 1000, "
          "\"bytes_per_s\": 512, \"last_keyframe_age_s\": 0.5, \"last_keyframe_timestamp_s\": 0.4, "
          "\"maps\": [\"1\"]}"),
      std::string::npos)
      << json;
  EXPECT_NE(json.find("\"edges\": [{\"a\": 1, \"b\": 2, \"weight\": 130, \"merged\": true}]"),
            std::string::npos);
  EXPECT_NE(json.find("\"merges\": [{\"t\": 2.5, \"a\": 1, \"b\": 2}]"), std::string::npos);
  EXPECT_NE(json.find("{\"maps\": [\"1\", \"2\"], \"merged\": true, \"points\": [["),
            std::string::npos);
  EXPECT_NE(json.find("\"events\": [{\"t\": 1, \"event\": \"merge\"}]"), std::string::npos);
}

TEST(WebView, FinalPageEmbedsTheStateSafely) {
  const std::string page = FinalPage("{\"events\": [{\"x\": \"</script><b>\"}]}");
  EXPECT_EQ(page.find("</script><b>"), std::string::npos);
  EXPECT_NE(page.find("<\\/script><b>"), std::string::npos);
}

TEST(EventTail, ReadsOnlyWholeNewLinesAndKeepsTheLast) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("event_tail_test_" + std::to_string(getpid()) + ".jsonl"))
                               .string();
  std::ofstream out(path);
  EventTail tail(path, 2);
  EXPECT_FALSE(tail.Poll());
  out << "{\"t\": 1}\n{\"t\": 2}\n{\"t\": 3" << std::flush;
  EXPECT_TRUE(tail.Poll());
  EXPECT_EQ(tail.Lines(), (std::vector<std::string>{"{\"t\": 1}", "{\"t\": 2}"}));
  out << "}\nnot json\n" << std::flush;
  EXPECT_TRUE(tail.Poll());
  EXPECT_EQ(tail.Lines(), (std::vector<std::string>{"{\"t\": 2}", "{\"t\": 3}"}));
  EXPECT_FALSE(tail.Poll());
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace dslam::mnode
