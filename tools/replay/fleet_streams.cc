#include "replay/fleet_streams.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/wire/messages.h"
#include "mnode/state/state_store.h"

namespace dslam::tools {
namespace fs = std::filesystem;

common::Trajectory RecordedStream::OwnTrajectory() const {
  common::Trajectory out;
  for (const auto& kf : keyframes) {
    if (kf->id.node != node) continue;  // sub-maps have frames of their own
    const auto it = poses.find(kf->id);
    const common::Sim3d& pose = it == poses.end() ? kf->map_from_kf : it->second;
    out.push_back({kf->timestamp_s, pose.ToRigid()});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.timestamp_s < b.timestamp_s; });
  return out;
}

namespace {
struct ManifestLine {
  uint32_t node = 0;
  std::string place, groundtruth;
};

common::Result<std::vector<ManifestLine>> ReadManifest(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::Status::Error("cannot read manifest " + path);
  std::vector<ManifestLine> lines;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    ManifestLine m;
    long long node = 0;
    if (!(fields >> node)) continue;  // blank
    if (!(fields >> m.place) || node <= 0 || node > common::kMaxNodeId)
      return common::Status::Error(path + ":" + std::to_string(number) +
                                   ": expected 'NODE PLACE [GROUNDTRUTH]'");
    m.node = static_cast<uint32_t>(node);
    fields >> m.groundtruth;
    if (!m.groundtruth.empty() && fs::path(m.groundtruth).is_relative())
      m.groundtruth = (fs::path(path).parent_path() / m.groundtruth).string();
    lines.push_back(m);
  }
  return lines;
}
}  // namespace

common::Result<std::vector<RecordedStream>> LoadStreams(const std::string& state_dir,
                                                        const std::string& manifest_path) {
  if (!fs::is_directory(fs::path(state_dir) / "keyframes"))
    return common::Status::Error(state_dir + " is not an mnode --state-dir (no keyframes/)");
  std::string manifest = manifest_path;
  if (manifest.empty() && fs::exists(fs::path(state_dir) / "streams.txt"))
    manifest = (fs::path(state_dir) / "streams.txt").string();
  mnode::StateStore store;
  DSLAM_RETURN_IF_ERROR(store.Open(state_dir).WithContext("--streams"));
  auto state = store.Load();
  if (!state.ok()) return state.status().WithContext("--streams " + state_dir);

  std::map<uint32_t, RecordedStream> by_node;
  for (const auto& kf : state->keyframes) {
    RecordedStream& s = by_node[common::MapOwner(kf->id.node)];
    s.node = common::MapOwner(kf->id.node);
    s.keyframes.push_back(kf);
    s.poses[kf->id] = kf->map_from_kf;
  }
  for (const auto& graph : state->pose_graphs) {
    auto it = by_node.find(graph->node);
    if (it == by_node.end()) continue;
    for (const auto& v : graph->vertices)
      if (it->second.poses.count(v.id)) it->second.poses[v.id] = v.map_from_kf;
    it->second.edges = graph->edges;
  }
  std::vector<RecordedStream> out;
  if (manifest.empty()) {
    for (auto& [node, s] : by_node) {
      s.place = "node" + std::to_string(node);
      out.push_back(std::move(s));
    }
  } else {
    auto lines = ReadManifest(manifest);
    if (!lines.ok()) return lines.status();
    for (const ManifestLine& m : *lines) {
      auto it = by_node.find(m.node);
      if (it == by_node.end())
        return common::Status::Error(manifest + " names node " + std::to_string(m.node) +
                                     ", which has no keyframes in " + state_dir);
      RecordedStream s = std::move(it->second);
      by_node.erase(it);
      s.place = m.place;
      s.groundtruth = m.groundtruth;
      if (!s.groundtruth.empty()) {
        auto truth = common::ReadTumTrajectory(s.groundtruth);
        if (!truth.ok())
          return truth.status().WithContext("ground truth of node " + std::to_string(m.node));
        s.truth = std::move(*truth);
      }
      out.push_back(std::move(s));
    }
  }
  if (out.empty()) return common::Status::Error("no keyframe streams in " + state_dir);
  for (auto& s : out)
    std::stable_sort(s.keyframes.begin(), s.keyframes.end(),
                     [](const auto& a, const auto& b) { return a->timestamp_s < b->timestamp_s; });
  return out;
}

}  // namespace dslam::tools
