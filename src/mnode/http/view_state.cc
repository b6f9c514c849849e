#include "mnode/http/view_state.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "common/map/keyframe_id.h"
#include "mnode/commands/event_log.h"

namespace dslam::mnode {
namespace {

// Which node is merged with which, and each member's map in the group's frame (the lowest
// node's first map): root_from_map per node.
std::map<uint32_t, std::pair<uint32_t, common::Sim3d>> MergeFrames(
    const std::vector<ViewMerge>& merges) {
  std::map<uint32_t, std::vector<std::pair<uint32_t, common::Sim3d>>> adjacent;  // to, to_from_this
  for (const ViewMerge& m : merges) {
    adjacent[m.node_b].push_back({m.node_a, m.map_a_from_map_b});
    adjacent[m.node_a].push_back({m.node_b, m.map_a_from_map_b.Inverse()});
  }
  std::map<uint32_t, std::pair<uint32_t, common::Sim3d>> frames;
  for (const auto& [start, unused] : adjacent) {  // ascending: the first seen is the root
    if (frames.count(start)) continue;
    frames[start] = {start, common::Sim3d()};
    std::vector<uint32_t> todo = {start};
    while (!todo.empty()) {
      const uint32_t at = todo.back();
      todo.pop_back();
      const common::Sim3d root_from_at = frames[at].second;
      for (const auto& [to, to_from_at] : adjacent[at]) {
        if (frames.count(to)) continue;  // a cycle of merges: the first path found wins
        frames[to] = {start, root_from_at * to_from_at.Inverse()};
        todo.push_back(to);
      }
    }
  }
  return frames;
}

// Two directions spanning the points best (the plane the cameras moved in), signs fixed so
// that the picture does not flip between updates.
void Project(const std::vector<Eigen::Vector3d>& p, std::vector<ViewPoint>* out) {
  Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& x : p) c += x;
  if (!p.empty()) c /= static_cast<double>(p.size());
  if (p.size() >= 3) {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& x : p) cov += (x - c) * (x - c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    if (eig.info() == Eigen::Success && eig.eigenvalues()(2) > 1e-12) {
      u = eig.eigenvectors().col(2);
      v = eig.eigenvectors().col(1);
      for (Eigen::Vector3d* axis : {&u, &v}) {
        Eigen::Index largest = 0;
        axis->cwiseAbs().maxCoeff(&largest);
        if ((*axis)(largest) < 0) *axis = -*axis;
      }
    }
  }
  for (size_t i = 0; i < p.size(); ++i) {
    (*out)[i].x = (p[i] - c).dot(u);
    (*out)[i].y = (p[i] - c).dot(v);
  }
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", std::isfinite(v) ? v : 0.0);
  return buf;
}

}  // namespace

std::vector<ViewPanel> LayoutPanels(const MnodeView& view) {
  const auto frames = MergeFrames(view.merges);
  // Panel key: the root node of a merged group, or the map id of a map on its own.
  struct Building {
    ViewPanel panel;
    std::set<uint32_t> maps;
    std::vector<Eigen::Vector3d> positions;
  };
  std::map<std::pair<int, uint32_t>, Building> panels;  // (0 merged | 1 alone, id)
  for (const auto& [node, keyframes] : view.keyframes) {
    for (const ViewKeyframe& kf : keyframes) {
      const auto frame = frames.find(kf.map);  // only a node's first map is merged
      const bool in_group = kf.map == node && frame != frames.end();
      Building& b = panels[{in_group ? 0 : 1, in_group ? frame->second.first : kf.map}];
      b.maps.insert(kf.map);
      b.positions.push_back(in_group ? frame->second.second * kf.position_in_map
                                     : kf.position_in_map);
      b.panel.points.push_back({0, 0, node, kf.map});
    }
  }
  std::vector<ViewPanel> out;
  for (auto& [key, b] : panels) {
    Project(b.positions, &b.panel.points);
    b.panel.maps.assign(b.maps.begin(), b.maps.end());
    b.panel.merged = key.first == 0 && b.maps.size() > 1;
    out.push_back(std::move(b.panel));
  }
  return out;
}

std::string ViewJson(const MnodeView& view) {
  const MnodeStatus& s = view.status;
  std::string nodes = "[";
  for (const NodeStatus& n : s.nodes) {
    std::set<uint32_t> maps;
    double last_timestamp = -1;
    if (auto it = view.keyframes.find(n.node); it != view.keyframes.end()) {
      for (const ViewKeyframe& kf : it->second) maps.insert(kf.map);
      if (!it->second.empty()) last_timestamp = it->second.back().timestamp_s;
    }
    std::string names = "[";
    for (uint32_t m : maps) names += (names.size() > 1 ? ", \"" : "\"") + common::MapName(m) + "\"";
    names += "]";
    NodeActivity activity;
    if (auto it = view.activity.find(n.node); it != view.activity.end()) activity = it->second;
    if (nodes.size() > 1) nodes += ", ";
    nodes += JsonObject()
                 .Add("node", n.node)
                 .AddRaw("connected", n.connected ? "true" : "false")
                 .Add("keyframes", static_cast<int64_t>(n.keyframes))
                 .Add("bytes_received", static_cast<int64_t>(n.bytes_received))
                 .Add("bytes_per_s", activity.bytes_per_s)
                 .Add("last_keyframe_age_s", activity.last_keyframe_age_s)
                 .Add("last_keyframe_timestamp_s", last_timestamp)
                 .AddRaw("maps", names)
                 .str();
  }
  nodes += "]";
  const std::string edges = FusionEdgesJson(s.edges);
  std::string merges = "[";
  for (const ViewMerge& m : view.merges) {
    if (merges.size() > 1) merges += ", ";
    merges += JsonObject().Add("t", m.t_s).Add("a", m.node_a).Add("b", m.node_b).str();
  }
  merges += "]";
  std::string panels = "[";
  for (const ViewPanel& p : LayoutPanels(view)) {
    std::string maps = "[", points = "[";
    for (uint32_t m : p.maps) maps += (maps.size() > 1 ? ", \"" : "\"") + common::MapName(m) + "\"";
    for (const ViewPoint& q : p.points) {
      if (points.size() > 1) points += ",";
      points += "[" + Number(q.x) + "," + Number(q.y) + "," + std::to_string(q.node) + ",\"" +
                common::MapName(q.map) + "\"]";
    }
    if (panels.size() > 1) panels += ", ";
    panels += JsonObject()
                  .AddRaw("maps", maps + "]")
                  .AddRaw("merged", p.merged ? "true" : "false")
                  .AddRaw("points", points + "]")
                  .str();
  }
  panels += "]";
  std::string events = "[";
  for (const std::string& e : view.events) events += (events.size() > 1 ? ",\n" : "") + e;
  events += "]";
  return JsonObject()
      .Add("uptime_s", s.uptime_s)
      .Add("listen", s.listen)
      .Add("merge_threshold", s.merge_threshold)
      .Add("keyframes_matched", static_cast<int64_t>(s.keyframes_matched))
      .Add("merges_issued", s.merges_issued)
      .Add("loop_closures_issued", s.loop_closures_issued)
      .AddRaw("nodes", nodes)
      .AddRaw("edges", edges)
      .AddRaw("merges", merges)
      .AddRaw("panels", panels)
      .AddRaw("events", events)
      .str();
}

}  // namespace dslam::mnode
