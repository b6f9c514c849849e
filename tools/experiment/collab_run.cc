#include "experiment/collab_run.h"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "experiment/process.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

// Numbers of the JSON array following "key": in `line` (our own event format).
std::vector<double> NumberArray(const std::string& line, const std::string& key, size_t from = 0) {
  std::vector<double> out;
  const auto k = line.find("\"" + key + "\"", from);
  if (k == std::string::npos) return out;
  const auto open = line.find('[', k);
  const auto close = line.find(']', open);
  if (open == std::string::npos || close == std::string::npos) return out;
  std::string body = line.substr(open + 1, close - open - 1);
  for (char& c : body)
    if (c == ',') c = ' ';
  std::istringstream in(body);
  double v;
  while (in >> v) out.push_back(v);
  return out;
}

std::optional<double> Number(const std::string& line, const std::string& key, size_t from = 0) {
  const auto k = line.find("\"" + key + "\"", from);
  if (k == std::string::npos) return std::nullopt;
  const auto colon = line.find(':', k);
  if (colon == std::string::npos) return std::nullopt;
  return std::strtod(line.c_str() + colon + 1, nullptr);
}

common::Status Render(const CollabRunOptions& o, const std::string& sequence, const std::string& dir) {
  if (fs::exists(dir + "/groundtruth.txt")) return common::Status::Ok();
  auto pid = Spawn({o.bin_dir + "/dslam-render", "--sequence", sequence, "--out", dir, "--seed",
                    std::to_string(o.seed), "--seconds", std::to_string(o.seconds)},
                   dir + ".log");
  if (!pid.ok()) return pid.status();
  if (WaitFor(*pid) != 0) return common::Status::Error("rendering " + sequence + " failed (" + dir + ".log)");
  return common::Status::Ok();
}

}  // namespace

common::Result<std::optional<MergeEvent>> ReadMergeEvent(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::Status::Error("no event log " + path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("\"event\": \"merge\"") == std::string::npos) continue;
    MergeEvent e;
    e.node_a = static_cast<uint32_t>(Number(line, "node_a").value_or(0));
    e.node_b = static_cast<uint32_t>(Number(line, "node_b").value_or(0));
    const auto at = line.find("\"map_a_from_map_b\"");
    const auto t = NumberArray(line, "t", at);
    const auto q = NumberArray(line, "q_xyzw", at);
    const auto s = Number(line, "s", at);
    if (at == std::string::npos || t.size() != 3 || q.size() != 4 || !s)
      return common::Status::Error(path + ": merge event without a readable transform");
    e.map_a_from_map_b = common::Sim3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]),
                                       Eigen::Vector3d(t[0], t[1], t[2]), *s);
    e.timestamps_a = NumberArray(line, "timestamps_a");
    e.timestamps_b = NumberArray(line, "timestamps_b");
    return std::optional<MergeEvent>(e);
  }
  return std::optional<MergeEvent>();
}

common::Result<CollabRunResult> RunCollaborative(const CollabRunOptions& o) {
  fs::create_directories(o.data_dir);
  fs::create_directories(o.out_dir);
  const std::string tag = "seed" + std::to_string(o.seed) + "-" + std::to_string(static_cast<int>(o.seconds)) + "s";
  const std::string data_a = o.data_dir + "/" + o.sequence_a + "-" + tag;
  const std::string data_b = o.data_dir + "/" + o.sequence_b + "-" + tag;
  DSLAM_RETURN_IF_ERROR(Render(o, o.sequence_a, data_a));
  DSLAM_RETURN_IF_ERROR(Render(o, o.sequence_b, data_b));

  CollabRunResult r;
  r.gt_a = data_a + "/groundtruth.txt";
  r.gt_b = data_b + "/groundtruth.txt";
  r.out_a = o.out_dir + "/enode1";
  r.out_b = o.out_dir + "/enode2";
  const int port = FreePort();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  auto mnode = Spawn({o.bin_dir + "/mnode", "--listen", address, "--out", o.out_dir + "/mnode"},
                     o.out_dir + "/mnode.log");
  if (!mnode.ok()) return mnode.status();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let it bind
  std::vector<pid_t> enodes;
  int node = 1;
  for (const auto& [data, out] : {std::pair{data_a, r.out_a}, std::pair{data_b, r.out_b}}) {
    std::vector<std::string> argv = {o.bin_dir + "/enode", "--node-id", std::to_string(node),
                                     "--mnode", address, "--dataset", data, "--format", "tum",
                                     "--calib", data + "/camera.yaml", "--out", out};
    argv.insert(argv.end(), o.enode_extra_args.begin(), o.enode_extra_args.end());
    auto pid = Spawn(argv, o.out_dir + "/enode" + std::to_string(node) + ".log");
    if (!pid.ok()) {
      Terminate(*mnode);
      for (pid_t p : enodes) Terminate(p);
      return pid.status();
    }
    enodes.push_back(*pid);
    ++node;
  }
  r.exit_a = WaitFor(enodes[0]);
  r.exit_b = WaitFor(enodes[1]);
  kill(*mnode, SIGTERM);
  r.exit_mnode = WaitFor(*mnode);
  auto merge = ReadMergeEvent(o.out_dir + "/mnode/events.jsonl");
  if (merge.ok()) r.merge = *merge;
  return r;
}

}  // namespace dslam::tools
