// End to end, the faults of docs/faults.md on real processes: node 1 replays S01-A-P20 and
// node 2 S01-B-0 (rendered, 10 s at 30 fps), each an enode process beside one mnode process
// on 127.0.0.1, and during the run
//   - a fault proxy between node 1 and the mnode delays every chunk and cuts the link twice
//     in the middle of a keyframe,
//   - the mnode is killed with SIGKILL and started again on its --state-dir,
//   - node 1 is killed with SIGKILL after the merge and started again from its map journal
//     (--load-map), a little further along its path; the mnode sends it the merge again.
// After each: every keyframe each enode produced is in the mnode's database exactly once,
// the merge happens once (never decided twice), both enodes hold it, and it is correct.
// Each test prints a "fault figures:" line (keyframes produced / received, time to recover,
// merge) for docs/faults.md.
#include <signal.h>
#include <sys/types.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/wire/map_file.h"
#include "experiment/collab_run.h"
#include "experiment/process.h"
#include "fault_proxy.h"
#include "support/output_files.h"
#include "support/rendered_sequence.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;
using dslam::testing::CountLines;
using dslam::testing::JsonInt;
using dslam::testing::ReadText;

const std::string kBin = DSLAM_BINARY_DIR "/bin";

// Polls `path` until it holds `needle` (true) or `seconds` pass (false).
bool WaitForText(const std::string& path, const std::string& needle, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (ReadText(path).find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

// Seconds of the day of a log line ("I20261214 20:09:36.303329 ..."); -1 if it has none.
double LogTime(const std::string& line) {
  std::smatch m;
  if (!std::regex_search(line, m, std::regex("^[IWEF][0-9]{8} ([0-9]{2}):([0-9]{2}):([0-9.]+)"))) return -1;
  return std::stoi(m[1]) * 3600.0 + std::stoi(m[2]) * 60.0 + std::stod(m[3]);
}

// The time of the first line of `path` holding `needle` at or after `after` (seconds of the
// day); -1 if none.
double FirstLineTime(const std::string& path, const std::string& needle, double after = 0) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const double t = LogTime(line);
    if (t >= after && line.find(needle) != std::string::npos) return t;
  }
  return -1;
}

// Keyframe ids the mnode's input module accepted from `node` (duplicates are logged
// otherwise), with how often each was accepted, over every log of the run.
std::map<std::string, int> KeyframesAccepted(const std::vector<std::string>& mnode_logs, uint32_t node) {
  std::map<std::string, int> ids;
  const std::regex accepted("\\] keyframe ([0-9.]+:[0-9]+) from node " + std::to_string(node) + " \\(");
  for (const std::string& log : mnode_logs) {
    std::ifstream in(log);
    std::smatch m;
    for (std::string line; std::getline(in, line);)
      if (std::regex_search(line, m, accepted)) ++ids[m[1]];
  }
  return ids;
}

// The keyframes a node produced: those of its saved map (every keyframe it finished, over
// all its runs, since each is journaled before it is sent).
std::set<std::string> KeyframesProduced(const std::string& map_file) {
  std::set<std::string> ids;
  auto map = common::ReadMapFile(map_file);
  EXPECT_TRUE(map.ok()) << map.message();
  if (map.ok())
    for (const auto& kf : map->keyframes) ids.insert(kf.id.ToString());
  return ids;
}

// The keyframes in an mnode --state-dir database of `node`'s maps.
std::set<std::string> KeyframesInStateDir(const std::string& state_dir, uint32_t node) {
  std::set<std::string> ids;
  for (const auto& dir : fs::directory_iterator(state_dir + "/keyframes")) {
    const uint32_t map = static_cast<uint32_t>(std::stoul(dir.path().filename().string()));
    if (common::MapOwner(map) != node) continue;
    for (const auto& file : fs::directory_iterator(dir.path()))
      if (file.path().extension() == ".kf")
        ids.insert(common::KeyframeId{map, static_cast<uint32_t>(std::stoul(file.path().stem().string()))}.ToString());
  }
  return ids;
}

// Every keyframe produced was accepted exactly once; returns how many were received.
int ExpectEachExactlyOnce(const std::set<std::string>& produced, const std::map<std::string, int>& accepted,
                          uint32_t node) {
  EXPECT_FALSE(produced.empty()) << "node " << node;
  for (const std::string& id : produced) {
    auto it = accepted.find(id);
    EXPECT_TRUE(it != accepted.end() && it->second == 1)
        << "node " << node << " keyframe " << id << " accepted " << (it == accepted.end() ? 0 : it->second)
        << " times";
  }
  for (const auto& [id, count] : accepted) EXPECT_TRUE(produced.count(id)) << id << " was never produced";
  return static_cast<int>(accepted.size());
}

class Processes {
 public:
  explicit Processes(std::string root) : root_(std::move(root)) {
    fs::remove_all(root_);
    fs::create_directories(root_);
    data_a_ = dslam::testing::RenderedSequence("S01-A-P20", 10.0, 30.0);
    data_b_ = dslam::testing::RenderedSequence("S01-B-0", 10.0, 30.0);
    port_ = FreePort();
  }
  ~Processes() {
    for (pid_t p : running_) {
      kill(p, SIGKILL);
      WaitFor(p);
    }
  }
  std::string mnode_address() const { return "127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  const std::string& root() const { return root_; }
  std::string data(int node) const { return node == 1 ? data_a_ : data_b_; }

  pid_t StartMnode(const std::string& name, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {kBin + "/mnode", "--listen", mnode_address(), "--out", root_ + "/" + name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return Start(argv, root_ + "/" + name + ".log");
  }
  pid_t StartEnode(int node, const std::string& name, const std::string& mnode, std::vector<std::string> extra = {}) {
    const std::string data = this->data(node);
    std::vector<std::string> argv = {kBin + "/enode", "--node-id", std::to_string(node), "--mnode", mnode,
                                     "--dataset", data, "--format", "tum", "--calib", data + "/camera.yaml",
                                     "--out", root_ + "/" + name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return Start(argv, root_ + "/" + name + ".log");
  }
  // Waits for a process (exit code), or signals it first.
  int Wait(pid_t pid) { return Forget(pid, WaitFor(pid)); }
  int Signal(pid_t pid, int signal) {
    kill(pid, signal);
    return Forget(pid, WaitFor(pid));
  }

  // The run as the experiment scoring reads it: node 1's output folder `out_a`.
  CollabRunResult Result(const std::string& out_a, const std::string& events) const {
    CollabRunResult r;
    r.gt_a = data_a_ + "/groundtruth.txt";
    r.gt_b = data_b_ + "/groundtruth.txt";
    r.out_a = root_ + "/" + out_a;
    r.out_b = root_ + "/enode2";
    r.events = events;
    auto merge = ReadMergeEvent(events);
    if (merge.ok()) r.merge = *merge;
    return r;
  }

 private:
  pid_t Start(const std::vector<std::string>& argv, const std::string& log) {
    auto pid = Spawn(argv, log);
    EXPECT_TRUE(pid.ok()) << pid.message();
    if (!pid.ok()) return -1;
    running_.push_back(*pid);
    return *pid;
  }
  int Forget(pid_t pid, int code) {
    running_.erase(std::remove(running_.begin(), running_.end(), pid), running_.end());
    return code;
  }

  std::string root_, data_a_, data_b_;
  int port_ = 0;
  std::vector<pid_t> running_;
};

// The merge of a run is correct (DESIGN.md scoring), within the bars of the e2e tests.
void ExpectGoodMerge(const CollabRunResult& run) {
  ASSERT_TRUE(run.merge.has_value()) << "no merge in " << run.events;
  auto score = ScoreRun(run);
  ASSERT_TRUE(score.ok()) << score.message();
  EXPECT_LT(score->translation_m, 0.05);
  EXPECT_LT(score->rotation_deg, 5.0);
  std::cout << "merge error " << score->translation_m * 100 << " cm, " << score->rotation_deg << " deg\n";
}

TEST(FaultE2e, ProxyDelaysAndCutsNodeOnesLinkMidKeyframeYetEveryKeyframeArrivesOnceAndTheyMerge) {
  Processes p(std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_fault_proxy");
  const pid_t mnode = p.StartMnode("mnode");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  common::testing::FaultProxy proxy(static_cast<uint16_t>(p.port()));
  proxy.SetDelay(std::chrono::milliseconds(2));
  // Keyframes are ~40 kB on the wire: both cuts fall inside a keyframe's frame.
  proxy.CutConnectionAfter(90'000);
  proxy.CutConnectionAfter(70'000);
  const pid_t a = p.StartEnode(1, "enode1", "127.0.0.1:" + std::to_string(proxy.port()),
                               {"--save-map", p.root() + "/node1.map"});
  const pid_t b = p.StartEnode(2, "enode2", p.mnode_address(), {"--save-map", p.root() + "/node2.map"});
  EXPECT_EQ(p.Wait(a), 0);
  EXPECT_EQ(p.Wait(b), 0);
  EXPECT_EQ(p.Signal(mnode, SIGTERM), 0);

  EXPECT_EQ(proxy.cuts(), 2);
  EXPECT_GE(proxy.connections(), 3);
  const std::string mnode_log = p.root() + "/mnode.log";
  EXPECT_GE(CountLines(mnode_log, "enode 1 disconnected"), 2);
  const int received_1 = ExpectEachExactlyOnce(KeyframesProduced(p.root() + "/node1.map"),
                                               KeyframesAccepted({mnode_log}, 1), 1);
  const int received_2 = ExpectEachExactlyOnce(KeyframesProduced(p.root() + "/node2.map"),
                                               KeyframesAccepted({mnode_log}, 2), 2);
  const std::string events = p.root() + "/mnode/events.jsonl";
  EXPECT_EQ(CountLines(events, "\"event\": \"merge\""), 1);
  EXPECT_GE(JsonInt(p.root() + "/enode1/stats.json", "merges"), 1);
  EXPECT_GE(JsonInt(p.root() + "/enode2/stats.json", "merges"), 1);
  ExpectGoodMerge(p.Result("enode1", events));

  // Time to recover: from each disconnect of node 1 to its next connection (mnode log).
  std::vector<double> recover;
  for (double after = 0;;) {
    const double down = FirstLineTime(mnode_log, "enode 1 disconnected", after);
    if (down < 0) break;
    const double up = FirstLineTime(mnode_log, "enode 1 connected", down);
    if (up < 0) break;
    recover.push_back(up - down);
    after = up;
  }
  EXPECT_GE(recover.size(), 2u);
  std::cout << "fault figures: proxy (2 ms per chunk, 2 cuts mid-keyframe): node 1 produced "
            << JsonInt(p.root() + "/enode1/stats.json", "keyframes") << ", received " << received_1
            << "; node 2 produced " << JsonInt(p.root() + "/enode2/stats.json", "keyframes") << ", received "
            << received_2 << "; reconnected after";
  for (double r : recover) std::cout << " " << r << " s";
  std::cout << "; duplicates dropped " << CountLines(mnode_log, "duplicate keyframe") << "; merges "
            << CountLines(events, "\"event\": \"merge\"") << std::endl;
}

TEST(FaultE2e, MnodeKilledWithSigkillAndRestartedOnItsStateDirLosesNothingAndStillMerges) {
  Processes p(std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_fault_mnode");
  const std::string state = p.root() + "/state";
  pid_t mnode = p.StartMnode("mnode", {"--state-dir", state});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const pid_t a = p.StartEnode(1, "enode1", p.mnode_address(), {"--save-map", p.root() + "/node1.map"});
  const pid_t b = p.StartEnode(2, "enode2", p.mnode_address(), {"--save-map", p.root() + "/node2.map"});
  // Mid-run: once node 1's third keyframe is in.
  ASSERT_TRUE(WaitForText(p.root() + "/mnode.log", "keyframe 1:2 from node 1", 300));
  EXPECT_EQ(p.Signal(mnode, SIGKILL), 128 + SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the enodes map on meanwhile
  mnode = p.StartMnode("mnode_restarted", {"--state-dir", state});
  const std::string log2 = p.root() + "/mnode_restarted.log";
  EXPECT_TRUE(WaitForText(log2, "enode 1 connected", 60));
  EXPECT_TRUE(WaitForText(log2, "enode 2 connected", 60));
  const double recovered_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_EQ(p.Wait(a), 0);
  EXPECT_EQ(p.Wait(b), 0);
  EXPECT_EQ(p.Signal(mnode, SIGTERM), 0);

  const std::vector<std::string> logs = {p.root() + "/mnode.log", log2};
  EXPECT_EQ(CountLines(log2, "restored "), 1);
  // The database (one file per keyframe id) holds exactly what each node produced, and no
  // keyframe was taken twice: the accepted line is logged once it is persisted, so one taken
  // before the kill is restored and comes back as a duplicate. (One the kill caught before it
  // was persisted was not acknowledged either; it was resent and taken by the restarted mnode.)
  int received[3] = {0, 0, 0};
  for (uint32_t node : {1u, 2u}) {
    const std::set<std::string> produced = KeyframesProduced(p.root() + "/node" + std::to_string(node) + ".map");
    const std::set<std::string> stored = KeyframesInStateDir(state, node);
    EXPECT_EQ(stored, produced) << "node " << node;
    for (const auto& [id, count] : KeyframesAccepted(logs, node)) EXPECT_EQ(count, 1) << id;
    received[node] = static_cast<int>(stored.size());
  }
  // One merge over both lives of the mnode: a merge made before the kill is not made again.
  const std::string events1 = p.root() + "/mnode/events.jsonl", events2 = p.root() + "/mnode_restarted/events.jsonl";
  const int merges_before = CountLines(events1, "\"event\": \"merge\"");
  EXPECT_EQ(merges_before + CountLines(events2, "\"event\": \"merge\""), 1);
  EXPECT_GE(JsonInt(p.root() + "/enode1/stats.json", "merges"), 1);
  EXPECT_GE(JsonInt(p.root() + "/enode2/stats.json", "merges"), 1);
  ExpectGoodMerge(p.Result("enode1", merges_before ? events1 : events2));
  std::cout << "fault figures: mnode kill -9 after node 1's 3rd keyframe, restarted 2 s later: node 1 produced "
            << JsonInt(p.root() + "/enode1/stats.json", "keyframes") << ", received " << received[1]
            << "; node 2 produced " << JsonInt(p.root() + "/enode2/stats.json", "keyframes") << ", received "
            << received[2] << "; both enodes reconnected " << recovered_s << " s after the kill; merge "
            << (merges_before ? "before" : "after") << " the kill, once" << std::endl;
}

TEST(FaultE2e, EnodeKilledWithSigkillAndRestartedFromItsJournalContinuesItsMapAndKeepsTheMerge) {
  Processes p(std::string(DSLAM_BINARY_DIR) + "/test_out/e2e_fault_enode");
  const pid_t mnode = p.StartMnode("mnode");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::string map1 = p.root() + "/node1.map";
  pid_t a = p.StartEnode(1, "enode1", p.mnode_address(), {"--save-map", map1});
  const pid_t b = p.StartEnode(2, "enode2", p.mnode_address(), {"--save-map", p.root() + "/node2.map"});
  // After the merge, mid-run: at node 1's next progress line (every 50 frames of 300).
  const std::string events = p.root() + "/mnode/events.jsonl";
  ASSERT_TRUE(WaitForText(events, "\"event\": \"merge\"", 300));
  int killed_at = 50;
  while (killed_at < 300 && CountLines(p.root() + "/enode1.log", "] frame " + std::to_string(killed_at) + ":"))
    killed_at += 50;
  ASSERT_LT(killed_at, 300) << "node 1 was done before the merge";
  ASSERT_TRUE(WaitForText(p.root() + "/enode1.log", "] frame " + std::to_string(killed_at) + ":", 300));
  EXPECT_EQ(p.Signal(a, SIGKILL), 128 + SIGKILL);
  EXPECT_TRUE(fs::exists(common::MapJournalPath(map1)));
  // The node comes back 1 s of camera time further along, on its journal.
  const auto restart = std::chrono::steady_clock::now();
  a = p.StartEnode(1, "enode1_restarted", p.mnode_address(),
                   {"--load-map", map1, "--save-map", map1, "--first", std::to_string(killed_at + 30)});
  const std::string log1b = p.root() + "/enode1_restarted.log";
  EXPECT_TRUE(WaitForText(log1b, "relocalised against keyframe", 120)) << ReadText(log1b);
  const double recovered_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - restart).count();
  EXPECT_EQ(p.Wait(a), 0);
  EXPECT_EQ(p.Wait(b), 0);
  EXPECT_EQ(p.Signal(mnode, SIGTERM), 0);

  EXPECT_EQ(CountLines(log1b, "continued from its journal"), 1);
  EXPECT_FALSE(fs::exists(common::MapJournalPath(map1)));  // the clean end folded it in
  const std::string stats1 = p.root() + "/enode1_restarted/stats.json";
  EXPECT_GE(JsonInt(stats1, "loaded_keyframes"), 3);
  EXPECT_GT(JsonInt(stats1, "keyframes"), JsonInt(stats1, "loaded_keyframes"));  // it went on mapping
  const std::string mnode_log = p.root() + "/mnode.log";
  const int received_1 = ExpectEachExactlyOnce(KeyframesProduced(map1), KeyframesAccepted({mnode_log}, 1), 1);
  const int received_2 = ExpectEachExactlyOnce(KeyframesProduced(p.root() + "/node2.map"),
                                               KeyframesAccepted({mnode_log}, 2), 2);
  // The merge is decided once; the restarted node holds it (sent again when it connected)
  // and node 2's map reached it.
  EXPECT_EQ(CountLines(events, "\"event\": \"merge\""), 1);
  EXPECT_GE(CountLines(events, "\"event\": \"merge_resent\""), 1);
  EXPECT_GE(JsonInt(stats1, "merges"), 1);
  EXPECT_GT(JsonInt(stats1, "peer_keyframes"), 0);
  EXPECT_GE(JsonInt(p.root() + "/enode2/stats.json", "merges"), 1);
  // Node 2 connected to the restarted node at its new address, and got its whole map again
  // (every keyframe loaded from the journal).
  int map_again = -1;
  {
    std::ifstream in(p.root() + "/enode2.log");
    const double restarted_at = FirstLineTime(log1b, "");
    const std::regex got("map of node 1 received: ([0-9]+) keyframes");
    std::smatch m;
    for (std::string line; std::getline(in, line);)
      if (LogTime(line) >= restarted_at && std::regex_search(line, m, got)) map_again = std::max(map_again, std::stoi(m[1]));
  }
  EXPECT_EQ(map_again, JsonInt(stats1, "loaded_keyframes"));
  // The node that sends its map connects to the other. Which one sends depends on whose map
  // was lighter when the merge was decided: node 2 finds the restarted node 1 at its new
  // address, or the restarted node 1 connects to node 2 again.
  int receiver = 0;
  {
    std::ifstream ev(events);
    const std::regex merge_line("\"event\": \"merge\".*\"receiver\": ([0-9]+)");
    std::smatch m;
    for (std::string line; receiver == 0 && std::getline(ev, line);)
      if (std::regex_search(line, m, merge_line)) receiver = std::stoi(m[1]);
  }
  ASSERT_TRUE(receiver == 1 || receiver == 2) << "no merge receiver in " << events;
  if (receiver == 1) {
    EXPECT_EQ(CountLines(p.root() + "/enode2.log", "peer 1 is now at"), 1);
  } else {
    EXPECT_GE(CountLines(log1b, "connected to peer 2"), 1);
  }
  ExpectGoodMerge(p.Result("enode1_restarted", events));
  std::cout << "fault figures: enode 1 kill -9 after the merge at frame " << killed_at << ", restarted at frame "
            << killed_at + 30 << " on its journal: node 1 produced "
            << KeyframesProduced(map1).size() << " (" << JsonInt(stats1, "loaded_keyframes")
            << " before the kill), received " << received_1 << "; node 2 produced "
            << JsonInt(p.root() + "/enode2/stats.json", "keyframes") << ", received " << received_2
            << "; relocalised into its map " << recovered_s
            << " s after the restart; merged once, before the kill, and held by the restarted node ("
            << JsonInt(stats1, "peer_keyframes") << " peer keyframes)" << std::endl;
}

}  // namespace
}  // namespace dslam::tools
