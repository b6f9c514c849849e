// The mnode executable: starts, survives garbage, stops with exit code 0 on SIGTERM.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <regex>
#include <thread>

#include "net_test_util.h"

extern char** environ;

namespace dslam {
namespace {

TEST(MnodeProcess, HelpExitsZero) {
  const std::string cmd = std::string(DSLAM_BINARY_DIR) + "/bin/mnode --help";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  char buffer[256];
  while (fgets(buffer, sizeof(buffer), p)) text += buffer;
  EXPECT_EQ(pclose(p), 0);
  EXPECT_NE(text.find("--listen"), std::string::npos);
  EXPECT_NE(text.find("--merge-threshold"), std::string::npos);
}

TEST(MnodeProcess, SurvivesGarbageAndStopsOnSigterm) {
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("mnode_process_test_" + std::to_string(getpid()))).string();
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  const std::string binary = std::string(DSLAM_BINARY_DIR) + "/bin/mnode";
  std::vector<std::string> args = {binary, "--listen", "127.0.0.1:0", "--out", out,
                                   "--node-id", "1000"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), environ), 0);
  close(pipe_fds[1]);

  // Reads the log until the listening line gives the port; a thread drains the rest.
  FILE* log = fdopen(pipe_fds[0], "r");
  std::regex listening("listening on 127\\.0\\.0\\.1:([0-9]+)");
  int port = 0;
  char line[4096];
  while (port == 0 && fgets(line, sizeof(line), log)) {
    std::cmatch m;
    if (std::regex_search(line, m, listening)) port = std::stoi(m[1]);
  }
  ASSERT_GT(port, 0);
  std::string rest;
  std::thread drain([&] {
    while (fgets(line, sizeof(line), log)) rest += line;
  });

  for (const std::string& junk : {std::string("\xff\xff\xff\xff", 4), std::string(1000, 'x'),
                                  std::string("\x00\x00\x00\x05hello", 9)}) {
    common::testing::RawPeer raw(static_cast<uint16_t>(port));
    ASSERT_TRUE(raw.connected());
    raw.SendBytes(junk);
    EXPECT_TRUE(raw.WaitClosed());
  }
  common::testing::RawPeer good(static_cast<uint16_t>(port));
  EXPECT_TRUE(good.Handshake(3));  // still serving

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  drain.join();
  fclose(log);
  ASSERT_TRUE(WIFEXITED(status)) << rest;
  EXPECT_EQ(WEXITSTATUS(status), 0) << rest;
  EXPECT_NE(rest.find("bad frame"), std::string::npos) << rest;
  EXPECT_NE(rest.find("stopped"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(out + "/events.jsonl"));
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace dslam
