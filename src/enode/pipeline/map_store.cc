#include "enode/pipeline/map_store.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "common/core/logging.h"

namespace dslam::enode {

common::SavedMap CollectOwnMap(const RunSnapshot& snapshot, const common::PoseGraph& graph,
                               uint32_t node) {
  common::SavedMap map;
  for (const auto& kf : snapshot.keyframes) {
    if (common::MapOwner(kf->id.node) != node) continue;
    common::Keyframe copy = *kf;  // cv::Mat members share their pixels
    if (auto it = snapshot.world_from_kf.find(kf->id); it != snapshot.world_from_kf.end())
      copy.map_from_kf = it->second;
    map.keyframes.push_back(std::move(copy));
  }
  map.pose_graph = graph;
  map.pose_graph.node = node;
  return map;
}

common::Status SaveMap(const RunSnapshot& snapshot, const common::PoseGraph& graph, uint32_t node,
                       const std::string& path) {
  const common::SavedMap map = CollectOwnMap(snapshot, graph, node);
  DSLAM_RETURN_IF_ERROR(common::WriteMapFile(map, path));
  DSLAM_LOG(INFO, "app") << "map saved to " << path << ": " << map.keyframes.size()
                         << " keyframes, " << map.pose_graph.edges.size()
                         << " pose-graph edges (revision " << map.pose_graph.revision << ")";
  return common::Status::Ok();
}

common::Result<common::SavedMap> LoadMap(const std::string& path, uint32_t node,
                                         const common::PinholeCamera& camera) {
  std::vector<std::string> notes;
  common::Result<common::SavedMap> map = common::ReadMapWithJournal(path, &notes);
  if (!map.ok()) return map.status();
  for (const std::string& n : notes) DSLAM_LOG(INFO, "app") << n;
  if (map->pose_graph.node != node)
    return common::Status::Error(path + ": the map is node " + std::to_string(map->pose_graph.node) +
                                 "'s, this node is " + std::to_string(node) +
                                 " (use the same --node-id)");
  auto close = [](double a, double b) { return std::abs(a - b) <= 1e-6 * std::max(1.0, std::abs(b)); };
  std::set<common::KeyframeId> ids;
  for (const common::Keyframe& kf : map->keyframes) {
    const common::PinholeCamera& c = kf.camera;
    if (c.width != camera.width || c.height != camera.height || !close(c.fx, camera.fx) ||
        !close(c.fy, camera.fy) || !close(c.cx, camera.cx) || !close(c.cy, camera.cy))
      return common::Status::Error(path + ": keyframe " + kf.id.ToString() +
                                   " was made with another camera (" + c.ToString() +
                                   ", this run: " + camera.ToString() + ")");
    ids.insert(kf.id);
  }
  for (const common::PoseGraphVertex& v : map->pose_graph.vertices)
    if (!ids.count(v.id))
      return common::Status::Error(path + ": pose-graph vertex " + v.id.ToString() +
                                   " has no keyframe");
  return map;
}

uint32_t NextLocalId(const common::SavedMap& map) {
  uint32_t next = 0;
  for (const common::Keyframe& kf : map.keyframes)
    if (common::SubmapIndex(kf.id.node) == 0) next = std::max(next, kf.id.local + 1);
  for (const common::PoseGraphVertex& v : map.pose_graph.vertices)
    if (common::SubmapIndex(v.id.node) == 0) next = std::max(next, v.id.local + 1);
  return next;
}

uint32_t NextSubmap(const common::SavedMap& map) {
  uint32_t next = 1;
  for (const common::PoseGraphVertex& v : map.pose_graph.vertices)
    next = std::max(next, common::SubmapIndex(v.id.node) + 1);
  for (const common::Keyframe& kf : map.keyframes) next = std::max(next, common::SubmapIndex(kf.id.node) + 1);
  return next;
}

}  // namespace dslam::enode
