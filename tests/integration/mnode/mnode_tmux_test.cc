// The mnode's terminal status as a person sees it: the mnode runs in a real terminal (tmux,
// 160x45) with two enodes joining and leaving, so log lines (stderr, the same terminal) come
// between the redraws; the captured screen holds exactly one status block, at the bottom,
// with the log above it, also after the window is resized. Skipped without tmux.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <sstream>
#include <thread>

#include "common/net/mnode_link.h"
#include "support/output_files.h"
#include "test_messages.h"

namespace dslam {
namespace {

std::string Shell(const std::string& command) {
  FILE* p = popen(command.c_str(), "r");
  if (!p) return "";
  std::string out;
  char buffer[4096];
  while (fgets(buffer, sizeof(buffer), p)) out += buffer;
  pclose(p);
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

struct Screen {
  int headers = 0;      // status blocks' first lines on screen
  int header_row = -1;  // 0-based row of the last one
  int log_lines = 0;
  std::vector<std::string> rows;
};

Screen Capture(const std::string& tmux) {
  Screen s;
  s.rows = Lines(Shell(tmux + " capture-pane -p -t status"));
  const std::regex header("^mnode 127\\.0\\.0\\.1:[0-9]+  up ");
  for (size_t i = 0; i < s.rows.size(); ++i) {
    if (std::regex_search(s.rows[i], header)) {
      ++s.headers;
      s.header_row = static_cast<int>(i);
    }
    if (s.rows[i].find("][app] enode ") != std::string::npos) ++s.log_lines;
  }
  return s;
}

std::string Dump(const Screen& s) {
  std::string out;
  for (const auto& r : s.rows) out += "|" + r + "\n";
  return out;
}

TEST(MnodeTerminal, OneStatusBlockRedrawnInPlaceWithTheLogAbove) {
  if (Shell("command -v tmux").empty()) GTEST_SKIP() << "tmux not installed";
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("mnode_tmux_test_" + std::to_string(getpid())))
          .string();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // Its own tmux server (socket name), nothing shared with a tmux the user runs.
  const std::string tmux =
      "tmux -L dslam_status_test_" + std::to_string(getpid()) + " -f /dev/null";
  const std::string mnode = std::string(DSLAM_BINARY_DIR) +
                            "/bin/mnode --listen 127.0.0.1:0 --out " + dir + " --status-file " +
                            dir + "/status.json";
  ASSERT_EQ(system((tmux + " new-session -d -s status -x 160 -y 45 'exec " + mnode + "'").c_str()),
            0);
  int port = 0;
  for (int i = 0; i < 100 && port == 0; ++i) {
    std::smatch m;
    const std::string status = dslam::testing::ReadText(dir + "/status.json");
    const std::regex listen("\"listen\": \"127\\.0\\.0\\.1:([0-9]+)\"");
    if (std::regex_search(status, m, listen) && m[1] != "0")
      port = std::stoi(m[1]);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_GT(port, 0);

  // Nodes come and go while the status redraws every second: log lines in between.
  for (int round = 0; round < 3; ++round) {
    common::MnodeLink link1, link2;
    ASSERT_TRUE(
        link1.Start("127.0.0.1", static_cast<uint16_t>(port), 1, "127.0.0.1:6001", {}).ok());
    ASSERT_TRUE(
        link2.Start("127.0.0.1", static_cast<uint16_t>(port), 2, "127.0.0.1:6002", {}).ok());
    ASSERT_TRUE(link1.SendKeyframe(common::testing::MakeTestKeyframe(1, round, 160, 120, 10)));
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    link1.Stop();
    link2.Stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // one more redraw
  Screen s = Capture(tmux);
  EXPECT_EQ(s.headers, 1) << Dump(s);
  EXPECT_GE(s.log_lines, 6) << "connect/disconnect lines above the block\n" << Dump(s);
  // The block is the screen's bottom: header, enode 1, enode 2.
  ASSERT_EQ(s.rows.size(), 45u) << Dump(s);
  EXPECT_EQ(s.header_row, 42) << Dump(s);
  EXPECT_EQ(s.rows[43].rfind("  enode 1", 0), 0u) << Dump(s);
  EXPECT_EQ(s.rows[44].rfind("  enode 2", 0), 0u) << Dump(s);

  // Resized: still one block, at the new bottom.
  ASSERT_EQ(system((tmux + " resize-window -t status -x 100 -y 30").c_str()), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(2200));
  s = Capture(tmux);
  EXPECT_EQ(s.headers, 1) << Dump(s);
  ASSERT_EQ(s.rows.size(), 30u) << Dump(s);
  EXPECT_EQ(s.header_row, 27) << Dump(s);
  for (const auto& row : s.rows) EXPECT_LE(row.size(), 100u);

  Shell(tmux + " send-keys -t status C-c");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Shell(tmux + " kill-server 2>/dev/null");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dslam
