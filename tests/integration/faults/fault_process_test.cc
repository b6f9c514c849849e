// kill -9 of a real mnode process (build/bin/mnode --state-dir): a restarted mnode with the
// same state directory still has every keyframe it acknowledged, and treats the enode's
// resent keyframes as duplicates.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <filesystem>
#include <regex>
#include <thread>

#include "common/net/mnode_link.h"
#include "net_test_util.h"
#include "test_messages.h"

extern char** environ;

namespace dslam {
namespace {

// A running mnode whose stderr is read until it prints its port; the rest is collected.
class MnodeProcess {
 public:
  MnodeProcess(const std::string& state, const std::string& out, const std::string& key_file) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    const std::string binary = std::string(DSLAM_BINARY_DIR) + "/bin/mnode";
    std::vector<std::string> args = {binary,  "--listen", "127.0.0.1:0", "--out",
                                     out,     "--state-dir", state,      "--key-file",
                                     key_file};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn(&pid_, binary.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    log_ = fdopen(fds[0], "r");
    const std::regex listening("listening on 127\\.0\\.0\\.1:([0-9]+)");
    char line[4096];
    while (port_ == 0 && fgets(line, sizeof(line), log_)) {
      head_ += line;
      std::cmatch m;
      if (std::regex_search(line, m, listening)) port_ = static_cast<uint16_t>(std::stoi(m[1]));
    }
    drain_ = std::thread([this] {
      char l[4096];
      while (fgets(l, sizeof(l), log_)) {
        std::lock_guard<std::mutex> lock(mutex_);
        rest_ += l;
      }
    });
  }
  ~MnodeProcess() { Kill(SIGKILL); }
  void Kill(int signal) {
    if (pid_ <= 0) return;
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = 0;
    drain_.join();
    fclose(log_);
  }
  uint16_t port() const { return port_; }
  std::string log() {
    std::lock_guard<std::mutex> lock(mutex_);
    return head_ + rest_;
  }

 private:
  pid_t pid_ = 0;
  FILE* log_ = nullptr;
  uint16_t port_ = 0;
  std::thread drain_;
  std::mutex mutex_;
  std::string head_, rest_;
};

// Bounded: 20 s.
bool Eventually(const std::function<bool()>& condition) {
  return common::testing::Eventually(condition, std::chrono::seconds(20));
}

TEST(FaultProcess, KillNineAndRestartWithSameStateDirKeepsData) {
  const auto base = std::filesystem::temp_directory_path() /
                    ("fault_process_" + std::to_string(getpid()));
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  const std::string state = (base / "state").string(), out = (base / "out").string();
  const std::string key_file = (base / "key").string();
  { std::ofstream(key_file) << "kill-nine-test-shared-key\n"; }
  common::MnodeLinkOptions options;
  options.initial_backoff = std::chrono::milliseconds(20);
  options.max_backoff = std::chrono::milliseconds(100);
  options.key_file = key_file;
  {
    MnodeProcess mnode(state, out, key_file);
    ASSERT_GT(mnode.port(), 0) << mnode.log();
    common::MnodeLink link;
    ASSERT_TRUE(link.Start("127.0.0.1", mnode.port(), 1, "", {}, options).ok());
    for (uint32_t i = 0; i < 4; ++i)
      ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
    // Acknowledged means persisted.
    ASSERT_TRUE(Eventually([&] { return link.connected() && link.unacked_messages() == 0; }))
        << mnode.log();
    mnode.Kill(SIGKILL);
    link.Stop();
  }
  MnodeProcess again(state, out, key_file);
  ASSERT_GT(again.port(), 0) << again.log();
  EXPECT_NE(again.log().find("restored 4 keyframes"), std::string::npos) << again.log();
  common::MnodeLink link;
  ASSERT_TRUE(link.Start("127.0.0.1", again.port(), 1, "", {}, options).ok());
  for (uint32_t i = 2; i < 6; ++i)  // 2 and 3 again: duplicates
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  ASSERT_TRUE(Eventually([&] { return link.connected() && link.unacked_messages() == 0; }))
      << again.log();
  const std::string log = again.log();
  EXPECT_NE(log.find("duplicate keyframe 1:2"), std::string::npos) << log;
  EXPECT_NE(log.find("duplicate keyframe 1:3"), std::string::npos) << log;
  EXPECT_NE(log.find("6 keyframes from this node"), std::string::npos) << log;
  link.Stop();
  again.Kill(SIGTERM);
  std::filesystem::remove_all(base);
}

TEST(FaultProcess, WrongKeyIsRefusedAndLogged) {
  const auto base = std::filesystem::temp_directory_path() /
                    ("fault_wrong_key_" + std::to_string(getpid()));
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  const std::string good = (base / "good").string(), bad = (base / "bad").string();
  { std::ofstream(good) << "the-right-shared-key-123\n"; }
  { std::ofstream(bad) << "a-wrong-shared-key-45678\n"; }
  MnodeProcess mnode((base / "state").string(), (base / "out").string(), good);
  ASSERT_GT(mnode.port(), 0) << mnode.log();
  common::MnodeLinkOptions options;
  options.key_file = bad;
  common::MnodeLink link;
  ASSERT_TRUE(link.Start("127.0.0.1", mnode.port(), 1, "", {}, options).ok());
  ASSERT_TRUE(Eventually([&] { return link.failed(); }));
  EXPECT_FALSE(link.connected());
  EXPECT_TRUE(Eventually([&] { return mnode.log().find("authentication failed") != std::string::npos; }))
      << mnode.log();
  link.Stop();
  mnode.Kill(SIGTERM);
  std::filesystem::remove_all(base);
}

}  // namespace
}  // namespace dslam
