// End to end: `dslam-experiment real` (Experiment III) on a short rendered pair given as two
// agents on sequences of their own (--agent DIR:tum, one ground-truth frame). The tool starts
// the mnode and both enodes as processes and writes experiment3.json/.md and the node plots;
// the report's fields are checked, and the merge is scored like Experiments I and II.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "experiment/collab_run.h"
#include "experiment/process.h"

namespace dslam::tools {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void Render(const std::string& sequence, const std::string& dir, double seconds) {
  auto pid = Spawn({DSLAM_BINARY_DIR "/bin/dslam-render", "--sequence", sequence, "--out", dir, "--seed", "1",
                    "--seconds", std::to_string(seconds), "--quiet"},
                   dir + ".log");
  ASSERT_TRUE(pid.ok()) << pid.message();
  ASSERT_EQ(WaitFor(*pid), 0) << "see " << dir << ".log";
}

TEST(RealExperiment, ScoresARenderedPairGivenAsTwoAgents) {
  const std::string root = std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_real";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root + "/data");
  ASSERT_NO_FATAL_FAILURE(Render("S01-A-P20", root + "/data/a", 8.0));
  ASSERT_NO_FATAL_FAILURE(Render("S01-B-0", root + "/data/b", 8.0));
  const std::string out = root + "/out";
  auto pid = Spawn({DSLAM_BINARY_DIR "/bin/dslam-experiment", "real", "--agent", root + "/data/a:tum", "--agent",
                    root + "/data/b", "--out", out},
                   root + "/experiment.log");
  ASSERT_TRUE(pid.ok()) << pid.message();
  ASSERT_EQ(WaitFor(*pid), 0) << ReadAll(root + "/experiment.log");

  const std::string json = ReadAll(out + "/experiment3.json");
  ASSERT_FALSE(json.empty());
  for (const char* key : {"merged", "merge_time_s", "merge_translation_pct", "merge_translation_m",
                          "merge_rotation_deg", "merge_scale_pct", "merge_keyframe_pairs", "merge_inlier_points",
                          "mnode_ms_per_keyframe_median", "mnode_ms_per_keyframe_p95", "nodes", "own_ate_pct",
                          "merged_ate_pct", "loop_closures", "tracking_losses", "submaps", "bytes_to_mnode",
                          "bytes_per_keyframe"})
    EXPECT_NE(json.find(std::string("\"") + key + "\""), std::string::npos) << key;
  EXPECT_NE(json.find("\"merged\": true"), std::string::npos) << json;
  // The rendered pair merges correctly (the experiments' criterion: 5 cm, 5 deg).
  const double joint_m = JsonNumber(json, "joint_path_m").value_or(0);
  EXPECT_GT(joint_m, 0.5);
  EXPECT_LT(JsonNumber(json, "merge_translation_m").value_or(1e9), 0.05);
  EXPECT_LT(JsonNumber(json, "merge_rotation_deg").value_or(1e9), 5.0);
  EXPECT_GT(JsonNumber(json, "merge_inlier_points").value_or(0), 0);
  // Two nodes, each initialised, with both maps' keyframes scored.
  const auto nodes = json.find("\"nodes\"");
  ASSERT_NE(nodes, std::string::npos);
  for (int n = 1; n <= 2; ++n) {
    const auto at = json.find("{\"node\": " + std::to_string(n) + ",", nodes);
    ASSERT_NE(at, std::string::npos) << "node " << n;
    const std::string initialised = "\"initialised\": true";
    EXPECT_EQ(json.compare(json.find("\"initialised\": ", at), initialised.size(), initialised), 0) << json;
    EXPECT_GE(JsonNumber(json, "own_ate_pct", at).value_or(-1), 0);
    const double merged_pct = JsonNumber(json, "merged_ate_pct", at).value_or(-1);
    EXPECT_GE(merged_pct, 0);
    EXPECT_LT(merged_pct, 5.0);
    EXPECT_GT(JsonNumber(json, "peer_keyframes", at).value_or(0), 0);
    EXPECT_GT(JsonNumber(json, "bytes_to_mnode", at).value_or(0), 0);
    EXPECT_TRUE(std::filesystem::exists(out + "/experiment3_node" + std::to_string(n) + ".png"));
  }
  const std::string md = ReadAll(out + "/experiment3.md");
  EXPECT_NE(md.find("## Merge"), std::string::npos);
  EXPECT_NE(md.find("## Nodes"), std::string::npos);
  RecordProperty("merge_translation_m", std::to_string(JsonNumber(json, "merge_translation_m").value_or(-1)));
  RecordProperty("merge_rotation_deg", std::to_string(JsonNumber(json, "merge_rotation_deg").value_or(-1)));
}

}  // namespace
}  // namespace dslam::tools
