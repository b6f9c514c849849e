// TLS on the daemons' channels (docs/faults.md, "TLS"): the enode's peer-to-peer merge links
// (CollabLink: the listener requires a certificate signed by the CA, the connecting enode
// checks the listener's), a real `bin/mnode` with TLS and a shared key serving a TLS
// MnodeLink while refusing a plain one and staying up, and both daemons refusing bad
// --tls-* files at start (exit 1 with a message, no crash).
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <thread>

#include "common/net/mnode_link.h"
#include "common/net/tls.h"
#include "enode/collab/collab_link.h"
#include "net_test_util.h"
#include "test_certificates.h"
#include "test_messages.h"

extern char** environ;

namespace dslam {
namespace {

using common::TlsContext;
using common::TlsOptions;
using common::TlsUse;
using common::testing::Inbox;
using common::testing::LeafFiles;
using common::testing::TestCertificates;

using common::testing::Eventually;  // default bound: 10 s

// A daemon of build/bin with stdout and stderr collected.
class Process {
 public:
  explicit Process(std::vector<std::string> args) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    args[0] = std::string(DSLAM_BINARY_DIR) + "/bin/" + args[0];
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, args[0].c_str(), &actions, nullptr, argv.data(), environ) != 0) pid_ = 0;
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    FILE* in = fdopen(fds[0], "r");
    reader_ = std::thread([this, in] {
      char line[4096];
      while (fgets(line, sizeof(line), in)) {
        std::lock_guard<std::mutex> lock(mutex_);
        log_ += line;
      }
      fclose(in);
    });
  }
  ~Process() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      Wait();
    }
    if (reader_.joinable()) reader_.join();
  }
  // Exit status (or 128 + signal).
  int Wait() {
    if (pid_ <= 0) return exit_;
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = 0;
    exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (reader_.joinable()) reader_.join();
    return exit_;
  }
  int Terminate() {
    if (pid_ > 0) kill(pid_, SIGTERM);
    return Wait();
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == 0) return true;
    pid_ = 0;
    exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  std::string log() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return log_;
  }
  bool WaitForLog(const std::string& needle) const {
    return Eventually([&] { return log().find(needle) != std::string::npos; });
  }
  // The port of "listening on 127.0.0.1:PORT", 0 if none shows up.
  uint16_t ListeningPort() const {
    const std::regex listening("listening on 127\\.0\\.0\\.1:([0-9]+)");
    uint16_t port = 0;
    Eventually([&] {
      std::smatch m;
      const std::string text = log();
      if (std::regex_search(text, m, listening)) port = static_cast<uint16_t>(std::stoi(m[1]));
      return port != 0;
    });
    return port;
  }

 private:
  pid_t pid_ = 0;
  int exit_ = -1;
  std::thread reader_;
  mutable std::mutex mutex_;
  std::string log_;
};

class TlsDaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = (std::filesystem::temp_directory_path() /
            ("dslam_tls_daemon_" + std::to_string(getpid()) + "_" + info->name()))
               .string();
    certs_ = std::make_unique<TestCertificates>(dir_);
    ca_ = certs_->MakeCa("ca");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::shared_ptr<TlsContext> Load(const LeafFiles& own, const std::string& ca, TlsUse use) {
    auto tls = TlsContext::Load(TlsOptions{own.cert, own.key, ca}, use);
    EXPECT_TRUE(tls.ok()) << tls.message();
    return tls.ok() ? *tls : nullptr;
  }

  std::string dir_;
  std::unique_ptr<TestCertificates> certs_;
  std::string ca_;
};

struct Peer {
  enode::CollabLink link;
  Inbox<uint32_t> connected;        // PeerConnected
  Inbox<common::Message> messages;  // PeerMessage payloads
  common::Status Start(uint32_t node, std::shared_ptr<TlsContext> tls) {
    enode::CollabLinkOptions options;
    options.node_id = node;
    options.tls = std::move(tls);
    return link.Start(options, [this](enode::CollabEvent event) {
      if (auto* c = std::get_if<enode::PeerConnected>(&event)) connected.Add(c->node);
      if (auto* m = std::get_if<enode::PeerMessage>(&event)) messages.Add(m->message);
      return true;  // taken (CollabLink::Sink)
    });
  }
};

TEST_F(TlsDaemonTest, PeerMergeLinksUseMutualTls) {
  certs_->MakeCa("rogue-ca");
  const LeafFiles a_files = certs_->MakeLeaf("ca", "enode-1");
  const LeafFiles b_files = certs_->MakeLeaf("ca", "enode-2");
  const LeafFiles rogue_files = certs_->MakeLeaf("rogue-ca", "enode-3");
  Peer a, b, rogue, plain;
  ASSERT_TRUE(a.Start(1, Load(a_files, ca_, TlsUse::kAcceptAndConnect)).ok());
  ASSERT_TRUE(b.Start(2, Load(b_files, ca_, TlsUse::kAcceptAndConnect)).ok());
  // The merge link: a connects to b's listener; objects flow both ways.
  ASSERT_TRUE(a.link.ConnectPeer(2, b.link.listen_address()).ok());
  ASSERT_TRUE(a.connected.WaitForCount(1));
  ASSERT_TRUE(b.connected.WaitForCount(1));
  EXPECT_EQ(b.connected.Items()[0], 1u);
  ASSERT_TRUE(
      a.link.SendToPeer(2, common::testing::MakeTestObject(1), common::Priority::kControl).ok());
  ASSERT_TRUE(b.messages.WaitForCount(1));
  EXPECT_TRUE(std::holds_alternative<common::VirtualObject>(b.messages.Items()[0]));
  ASSERT_TRUE(
      b.link.SendToPeer(1, common::testing::MakeTestObject(2), common::Priority::kControl).ok());
  ASSERT_TRUE(a.messages.WaitForCount(1));
  // An enode whose certificate another CA signed (it trusts b's CA, b does not trust it) and
  // a plain enode are refused by b's listener.
  ASSERT_TRUE(rogue.Start(3, Load(rogue_files, ca_, TlsUse::kAcceptAndConnect)).ok());
  ASSERT_TRUE(rogue.link.ConnectPeer(2, b.link.listen_address()).ok());
  ASSERT_TRUE(plain.Start(4, nullptr).ok());
  ASSERT_TRUE(plain.link.ConnectPeer(2, b.link.listen_address()).ok());
  EXPECT_FALSE(rogue.connected.WaitForCount(1, std::chrono::milliseconds(1500)));
  EXPECT_FALSE(plain.connected.WaitForCount(1, std::chrono::milliseconds(100)));
  EXPECT_FALSE(b.link.HasPeer(3));
  EXPECT_FALSE(b.link.HasPeer(4));
  EXPECT_EQ(b.connected.Items().size(), 1u);
  // b still serves its merged peer.
  ASSERT_TRUE(
      a.link.SendToPeer(2, common::testing::MakeTestObject(1), common::Priority::kControl).ok());
  EXPECT_TRUE(b.messages.WaitForCount(2));
  plain.link.Stop();
  rogue.link.Stop();
  a.link.Stop();
  b.link.Stop();
}

TEST_F(TlsDaemonTest, MnodeServesTlsEnodesWithKeyAndRefusesPlainOnesWithoutStopping) {
  const LeafFiles mnode_files = certs_->MakeLeaf("ca", "mnode");
  const LeafFiles enode_files = certs_->MakeLeaf("ca", "enode-1");
  const std::string key_file = certs_->WriteFile("key", "tls-daemon-test-shared-key\n");
  Process mnode({"mnode", "--listen", "127.0.0.1:0", "--out", dir_ + "/out", "--node-id", "1000",
                 "--key-file", key_file, "--tls-cert", mnode_files.cert, "--tls-key",
                 mnode_files.key, "--tls-ca", ca_, "--no-status"});
  const uint16_t port = mnode.ListeningPort();
  ASSERT_GT(port, 0) << mnode.log();
  EXPECT_NE(mnode.log().find("TLS on: certificate"), std::string::npos) << mnode.log();

  common::MnodeLinkOptions options;
  options.initial_backoff = std::chrono::milliseconds(20);
  options.max_backoff = std::chrono::milliseconds(200);
  options.key_file = key_file;
  {  // A plain enode with the right key: the TLS handshake fails, the mnode carries on.
    common::MnodeLink plain;
    ASSERT_TRUE(plain.Start("127.0.0.1", port, 2, "", {}, options).ok());
    EXPECT_TRUE(mnode.WaitForLog("TLS handshake failed")) << mnode.log();
    EXPECT_FALSE(plain.connected());
    plain.Stop();
  }
  ASSERT_TRUE(mnode.running());
  options.connection.tls = Load(enode_files, ca_, TlsUse::kAcceptAndConnect);
  common::MnodeLink link;
  ASSERT_TRUE(link.Start("127.0.0.1", port, 1, "", {}, options).ok());
  for (uint32_t i = 0; i < 2; ++i)
    ASSERT_TRUE(link.SendKeyframe(common::testing::MakeTestKeyframe(1, i, 320, 240, 20)));
  // Acknowledged: stored by the mnode.
  ASSERT_TRUE(Eventually([&] { return link.connected() && link.unacked_messages() == 0; }))
      << mnode.log();
  EXPECT_TRUE(mnode.WaitForLog("authenticated, TLSv1.3")) << mnode.log();
  link.Stop();
  EXPECT_EQ(mnode.Terminate(), 0) << mnode.log();
}

TEST_F(TlsDaemonTest, DaemonsRefuseBadTlsFilesAtStart) {
  const LeafFiles files = certs_->MakeLeaf("ca", "node");
  const LeafFiles other = certs_->MakeLeaf("ca", "other");
  const std::string missing = dir_ + "/missing.pem";
  const std::string garbage = certs_->WriteFile("garbage.pem", "not a certificate\n");
  const std::string out = dir_ + "/out";
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<std::string> enode = {"enode", "--dataset", dir_ + "/none",      "--format",
                                          "tum",   "--calib",   dir_ + "/none.yaml", "--out",
                                          out,     "--mnode",   "127.0.0.1:9"};
  auto with = [](std::vector<std::string> base, std::vector<std::string> more) {
    base.insert(base.end(), more.begin(), more.end());
    return base;
  };
  const std::vector<Case> cases = {
      {{"mnode", "--listen", "127.0.0.1:0", "--out", out, "--no-status", "--tls-cert", missing,
        "--tls-key", files.key},
       "cannot read --tls-cert '" + missing + "'"},
      {{"mnode", "--listen", "127.0.0.1:0", "--out", out, "--no-status", "--tls-cert", files.cert},
       "--tls-cert needs --tls-key"},
      {{"mnode", "--listen", "127.0.0.1:0", "--out", out, "--no-status", "--tls-cert", garbage,
        "--tls-key", files.key},
       "is not a PEM certificate"},
      {with(enode, {"--tls-cert", files.cert, "--tls-key", other.key, "--tls-ca", ca_}),
       "does not belong to --tls-cert"},
      {with(enode, {"--tls-cert", files.cert, "--tls-key", files.key}), "TLS needs --tls-ca"},
      {with(enode, {"--tls-cert", files.cert, "--tls-key", files.key, "--tls-ca", garbage}),
       "holds no PEM CA certificate"},
      {with(enode, {"--tls-verify-host"}), "--tls-verify-host needs TLS"},
  };
  for (const Case& c : cases) {
    Process process(c.args);
    EXPECT_EQ(process.Wait(), 1) << process.log();
    EXPECT_NE(process.log().find(c.message), std::string::npos)
        << "expected '" << c.message << "' in:\n"
        << process.log();
  }
  for (const std::string daemon : {"mnode", "enode"}) {
    Process help({daemon, "--help"});
    EXPECT_EQ(help.Wait(), 0);
    EXPECT_NE(help.log().find("--tls-cert"), std::string::npos) << help.log();
    EXPECT_NE(help.log().find("--tls-ca"), std::string::npos) << help.log();
  }
}

}  // namespace
}  // namespace dslam
