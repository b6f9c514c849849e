#include "mnode/commands/command_planner.h"

#include <algorithm>
#include <cmath>

#include "common/core/logging.h"

namespace dslam::mnode {

CommandPlanner::CommandPlanner(FusionGraphOptions options, EventLog* log)
    : graph_(options), log_(log) {}

std::vector<OutgoingCommand> CommandPlanner::SetNodeAddress(uint32_t node, const std::string& address) {
  const auto old = addresses_.find(node);
  const bool moved = old != addresses_.end() && old->second != address;
  addresses_[node] = address;
  graph_.AddNode(node);
  // A node that connects again may be a restarted process that knows nothing of its
  // merges, and its peers must learn its new merge listener: issued merges are delivered
  // again (an enode ignores a merge it already has, apart from a new peer address).
  std::vector<OutgoingCommand> again;
  for (OutgoingCommand& issued : issued_merges_) {
    auto& merge = std::get<common::MergeCommand>(issued.command);
    if (issued.to_node != node && !(merge.peer_node == node && moved)) continue;
    if (const auto a = addresses_.find(merge.peer_node); a != addresses_.end()) merge.peer_address = a->second;
    again.push_back(issued);
    DSLAM_LOG(INFO, "commands") << "merge of nodes " << issued.to_node << " and " << merge.peer_node
                                << " sent to node " << issued.to_node << " again (node " << node
                                << " connected at '" << address << "')";
    if (log_)
      log_->Write("merge_resent", JsonObject()
                                      .Add("to_node", issued.to_node)
                                      .Add("peer_node", merge.peer_node)
                                      .Add("peer_address", merge.peer_address));
  }
  return again;
}

void CommandPlanner::SetNodeSize(uint32_t node, int keyframes) { graph_.SetNodeSize(node, keyframes); }

common::MergeCommand CommandPlanner::MakeMergeCommand(const MergeDecision& d, bool for_a,
                                                      const FusionGraph::PoseLookup& poses) const {
  common::MergeCommand c;
  const uint32_t own = for_a ? d.node_a : d.node_b;
  c.peer_node = for_a ? d.node_b : d.node_a;
  auto addr = addresses_.find(c.peer_node);
  c.peer_address = addr == addresses_.end() ? "" : addr->second;
  c.own_map_from_peer_map = for_a ? d.map_a_from_map_b : d.map_a_from_map_b.Inverse();
  for (const auto& o : d.overlaps) {
    common::KeyframeCorrespondence k;
    k.own = for_a ? o.a : o.b;
    k.peer = for_a ? o.b : o.a;
    k.own_from_peer = PairThroughMaps(k.own, k.peer, c.own_map_from_peer_map, poses)
                          .value_or(for_a ? o.a_from_b : o.a_from_b.Inverse());
    k.inliers = o.inliers;
    c.correspondences.push_back(k);
  }
  c.send_map = d.receiver != own;
  return c;
}

std::optional<common::Sim3d> CommandPlanner::RefittedTransform(uint32_t a, uint32_t b,
                                                               const FusionGraph::PoseLookup& poses,
                                                               bool* refitted) {
  *refitted = false;
  // Refitted once the pair's overlaps have grown by a quarter (at least 4) since the last
  // fit: a fit pools every point of every pair, so refitting on each one would cost the
  // decision latency of a large fleet O(pairs^2).
  const Key key = MakeKey(a, b);
  const size_t n = graph_.NumOverlaps(a, b);
  auto cached = refits_.find(key);
  if (cached == refits_.end() || n >= cached->second.overlaps + std::max<size_t>(4, cached->second.overlaps / 4)) {
    const std::optional<common::Sim3d> fit = graph_.MapTransform(key.first, key.second, poses);
    if (!fit) return std::nullopt;
    cached = refits_.insert_or_assign(key, Refit{n, *fit}).first;
    *refitted = true;
  }
  return a == key.first ? cached->second.map_a_from_map_b : cached->second.map_a_from_map_b.Inverse();
}

std::optional<common::Sim3d> CommandPlanner::PairThroughMaps(common::KeyframeId a, common::KeyframeId b,
                                                             const common::Sim3d& map_a_from_map_b,
                                                             const FusionGraph::PoseLookup& poses) {
  const std::optional<common::Sim3d> pa = poses(a), pb = poses(b);
  if (!pa || !pb) return std::nullopt;
  return pa->Inverse() * map_a_from_map_b * *pb;
}

std::optional<uint32_t> CommandPlanner::VertexOf(uint32_t map) const {
  const uint32_t node = common::MapOwner(map);
  if (map == node || joined_maps_.Same(map, node)) return node;
  return std::nullopt;
}

std::optional<KeyframeOverlap> CommandPlanner::ToKeyframeOverlap(const DetectedOverlap& o) const {
  const std::optional<uint32_t> va = VertexOf(o.query.node), vb = VertexOf(o.match.node);
  if (!va || !vb) return std::nullopt;
  KeyframeOverlap k;
  k.vertex_a = *va;
  k.vertex_b = *vb;
  k.a = o.query;
  k.b = o.match;
  k.a_from_b = o.query_from_match;
  k.inliers = o.inliers;
  k.matches = o.matches;
  k.points_in_a = o.points_in_query;
  k.points_in_b = o.points_in_match;
  k.sigma_a = o.depth_sigma_query;
  k.sigma_b = o.depth_sigma_match;
  k.bearing_a = o.bearing_sigma_query;
  k.bearing_b = o.bearing_sigma_match;
  return k;
}

void CommandPlanner::RestoreOverlap(const DetectedOverlap& overlap) {
  if (overlap.same_node()) return;
  if (std::optional<KeyframeOverlap> k = ToKeyframeOverlap(overlap)) graph_.AddOverlap(std::move(*k));
}

void CommandPlanner::AddMapPair(common::KeyframeId a, common::KeyframeId b, int inliers) {
  const std::optional<uint32_t> va = VertexOf(a.node), vb = VertexOf(b.node);
  if (!va || !vb || *va == *vb) return;
  const Key key = MakeKey(*va, *vb);
  std::vector<MapPair>& pairs = map_pairs_[key];
  const auto same = [&](const MapPair& p) { return LoopKey(p.first, p.second) == LoopKey(a, b); };
  if (std::any_of(pairs.begin(), pairs.end(), same)) return;
  pairs.push_back(*va == key.first ? MapPair{a, b, inliers} : MapPair{b, a, inliers});
}

void CommandPlanner::RestoreIssuedMerge(uint32_t to_node, const common::MergeCommand& command) {
  graph_.MarkMerged(to_node, command.peer_node);
  issued_merges_.push_back({to_node, command});
  const Key key = MakeKey(to_node, command.peer_node);
  decided_.emplace(key, to_node == key.first ? command.own_map_from_peer_map
                                             : command.own_map_from_peer_map.Inverse());
  for (const common::KeyframeCorrespondence& k : command.correspondences) {
    loops_.insert(LoopKey(k.own, k.peer));
    AddMapPair(k.own, k.peer, k.inliers);
  }
}

void CommandPlanner::RestoreLoop(common::KeyframeId a, common::KeyframeId b, int inliers) {
  loops_.insert(LoopKey(a, b));
  if (common::MapOwner(a.node) == common::MapOwner(b.node)) return;
  const std::optional<uint32_t> va = VertexOf(a.node), vb = VertexOf(b.node);
  if (va && vb && graph_.Joined(*va, *vb)) AddMapPair(a, b, inliers);
}

void CommandPlanner::OnKeyframe(common::KeyframeId id) {
  if (!maps_seen_.insert(id.node).second || common::SubmapIndex(id.node) == 0) return;
  DSLAM_LOG(INFO, "commands") << "node " << common::MapOwner(id.node) << " started sub-map "
                              << common::MapName(id.node) << " (first keyframe " << id.ToString() << ")";
  graph_.AddNode(id.node);
  if (log_)
    log_->Write("submap", JsonObject()
                              .Add("node", common::MapOwner(id.node))
                              .Add("map", common::MapName(id.node))
                              .Add("keyframe", id.ToString()));
}

void CommandPlanner::OnPoseGraph(const common::PoseGraph& graph) {
  for (const common::PoseGraphEdge& e : graph.edges) {
    const uint32_t a = e.from.node, b = e.to.node;
    if (a == b || common::MapOwner(a) != common::MapOwner(b)) continue;
    const uint32_t ra = joined_maps_.Find(a), rb = joined_maps_.Find(b);
    if (ra == rb) continue;
    // The node's first map (the smaller id) stays the root.
    joined_maps_.Join(std::max(ra, rb), std::min(ra, rb));
    DSLAM_LOG(INFO, "commands") << "node " << common::MapOwner(a) << " joined maps "
                                << common::MapName(ra) << " and " << common::MapName(rb);
    if (log_)
      log_->Write("submap_joined", JsonObject()
                                       .Add("node", common::MapOwner(a))
                                       .Add("map_a", common::MapName(std::min(ra, rb)))
                                       .Add("map_b", common::MapName(std::max(ra, rb)))
                                       .Add("edge", e.from.ToString() + " - " + e.to.ToString()));
  }
}

std::vector<OutgoingCommand> CommandPlanner::OnOverlaps(const std::vector<DetectedOverlap>& overlaps,
                                                        const FusionGraph::PoseLookup& poses) {
  std::vector<OutgoingCommand> out;
  for (const auto& o : overlaps) {
    if (o.same_node()) {
      if (!loops_.insert(LoopKey(o.query, o.match)).second) continue;
      common::LoopClosureCommand c{o.query, o.match, o.query_from_match, o.inliers};
      out.push_back({common::MapOwner(o.query.node), c});
      ++loops_issued_;
      DSLAM_LOG(INFO, "commands") << "loop closure " << o.query.ToString() << " <-> "
                                  << o.match.ToString() << " (" << o.inliers << " inliers)";
      if (log_)
        log_->Write("loop_closure", JsonObject()
                                        .Add("node", common::MapOwner(o.query.node))
                                        .AddRaw("joins_maps", !joined_maps_.Same(o.query.node, o.match.node) ? "true" : "false")
                                        .Add("a", o.query.ToString())
                                        .Add("b", o.match.ToString())
                                        .Add("matches", o.matches)
                                        .Add("inliers", o.inliers)
                                        .Add("a_from_b", o.query_from_match));
      continue;
    }
    std::optional<KeyframeOverlap> k = ToKeyframeOverlap(o);
    if (!k) {
      DSLAM_VLOG(1, "commands") << "overlap " << o.query.ToString() << " ~ " << o.match.ToString()
                                << " waits: a sub-map not joined to its node's map yet";
      continue;
    }
    const uint32_t va = k->vertex_a, vb = k->vertex_b;
    const bool young = graph_.IsYoung(*k);
    graph_.AddOverlap(std::move(*k));
    DSLAM_VLOG(1, "commands") << "overlap " << o.query.ToString() << " ~ " << o.match.ToString()
                              << ": c = " << graph_.Weight(va, vb);
    if (log_)
      log_->Write("overlap", JsonObject()
                                 .Add("a", o.query.ToString())
                                 .Add("b", o.match.ToString())
                                 .Add("matches", o.matches)
                                 .Add("inliers", o.inliers)
                                 .Add("weight", graph_.Weight(va, vb)));
    // Maps already merged keep learning: each later verified pair becomes an edge of both
    // nodes' joined graphs (a loop closure across the maps), once per keyframe pair. Not
    // with a node's first keyframes, whose depth is biased (as for the merge decision).
    if (graph_.options().edges_after_merge && graph_.Joined(va, vb) && !young &&
        loops_.insert(LoopKey(o.query, o.match)).second) {
      const Key key = MakeKey(va, vb);
      const bool query_first = va == key.first;
      std::vector<MapPair>& pairs = map_pairs_[key];
      pairs.push_back(query_first ? MapPair{o.query, o.match, o.inliers} : MapPair{o.match, o.query, o.inliers});
      // The pair's edge is the maps' transform refitted on every pair so far (pooled points,
      // as the decision was fitted), seen between these two keyframes: one pair's own RANSAC
      // estimate, from a few dozen points, is much less precise. A new fit supersedes the
      // earlier ones: every pair sent before (the decision's too) is sent again with it, so
      // that the joined graphs hold one estimate of the maps' transform, not an average of
      // the decision and each refit weighted by how many pairs each happened to carry.
      bool refitted = false;
      const std::optional<common::Sim3d> refit = RefittedTransform(key.first, key.second, poses, &refitted);
      auto send = [&](common::KeyframeId a, common::KeyframeId b, const common::Sim3d& a_from_b, int inliers) {
        out.push_back({common::MapOwner(a.node), common::LoopClosureCommand{a, b, a_from_b, inliers}});
        out.push_back({common::MapOwner(b.node), common::LoopClosureCommand{b, a, a_from_b.Inverse(), inliers}});
      };
      if (refit && refitted)
        for (size_t i = 0; i + 1 < pairs.size(); ++i)
          if (auto through = PairThroughMaps(pairs[i].first, pairs[i].second, *refit, poses))
            send(pairs[i].first, pairs[i].second, *through, pairs[i].inliers);
      std::optional<common::Sim3d> through;
      if (refit) through = PairThroughMaps(o.query, o.match, query_first ? *refit : refit->Inverse(), poses);
      const common::Sim3d query_from_match = through.value_or(o.query_from_match);
      send(o.query, o.match, query_from_match, o.inliers);
      ++inter_map_issued_;
      DSLAM_LOG(INFO, "commands") << "maps merged already: " << o.query.ToString() << " <-> "
                                  << o.match.ToString() << " (" << o.inliers
                                  << " inliers) goes to both nodes' joined graphs"
                                  << (refitted && pairs.size() > 1
                                          ? ", with the " + std::to_string(pairs.size() - 1) +
                                                " pairs before it, on the new fit"
                                          : "");
      // How far the refitted transform has moved from the decision (direct merges only).
      const auto decided = decided_.find(key);
      std::optional<common::Sim3d> moved;
      if (refit && decided != decided_.end()) {
        moved = decided->second.Inverse() * *refit;
        moved_deg_[key] = Eigen::AngleAxisd(moved->rotation).angle() * 180.0 / M_PI;
      }
      if (log_) {
        JsonObject event;
        event.Add("node_a", common::MapOwner(o.query.node))
            .Add("node_b", common::MapOwner(o.match.node))
            .Add("a", o.query.ToString())
            .Add("b", o.match.ToString())
            .Add("matches", o.matches)
            .Add("inliers", o.inliers)
            .Add("a_from_b", query_from_match)
            .Add("resent_pairs", refitted ? static_cast<int>(pairs.size()) - 1 : 0);
        if (moved)
          event.Add("refit_moved_deg", moved_deg_[key])
              .Add("refit_moved_translation", moved->translation.norm())
              .Add("refit_scale_ratio", moved->scale);
        log_->Write("inter_map_edge", event);
      }
    }
  }
  while (auto d = graph_.NextMerge(poses)) {
    ++merges_issued_;
    out.push_back({d->node_a, MakeMergeCommand(*d, true, poses)});
    out.push_back({d->node_b, MakeMergeCommand(*d, false, poses)});
    issued_merges_.push_back(out[out.size() - 2]);
    issued_merges_.push_back(out.back());
    const Key key = MakeKey(d->node_a, d->node_b);
    const bool a_first = d->node_a == key.first;
    decided_[key] = a_first ? d->map_a_from_map_b : d->map_a_from_map_b.Inverse();
    std::vector<MapPair>& sent = map_pairs_[key];
    for (const auto& o : d->overlaps) {
      sent.push_back(a_first ? MapPair{o.a, o.b, o.inliers} : MapPair{o.b, o.a, o.inliers});
      loops_.insert(LoopKey(o.a, o.b));
    }
    DSLAM_LOG(INFO, "commands") << "merge nodes " << d->node_a << " and " << d->node_b
                                << " (c = " << d->weight << ", " << d->overlaps.size()
                                << " keyframe pairs, " << d->inlier_points
                                << " points); node " << d->receiver << " receives the map";
    std::string times_a = "[", times_b = "[";
    for (const auto& o : d->overlaps) {
      const auto ta = timestamp_of_ ? timestamp_of_(o.a) : std::nullopt;
      const auto tb = timestamp_of_ ? timestamp_of_(o.b) : std::nullopt;
      if (!ta || !tb) continue;
      times_a += (times_a.size() > 1 ? ", " : "") + std::to_string(*ta);
      times_b += (times_b.size() > 1 ? ", " : "") + std::to_string(*tb);
    }
    times_a += "]";
    times_b += "]";
    // The keyframe pairs behind the merge (dslam-inspect --merge draws them).
    std::string pairs = "[";
    for (const auto& o : d->overlaps)
      pairs += (pairs.size() > 1 ? ", " : "") + JsonObject()
                                                    .Add("a", o.a.ToString())
                                                    .Add("b", o.b.ToString())
                                                    .Add("matches", o.matches)
                                                    .Add("inliers", o.inliers)
                                                    .str();
    pairs += "]";
    if (record_merge_) {
      const common::Status recorded = record_merge_(out[out.size() - 2], out.back());
      if (!recorded.ok())
        DSLAM_LOG(ERROR, "commands") << "merge of nodes " << d->node_a << " and " << d->node_b
                                     << " not persisted: " << recorded.message();
    }
    if (log_)
      log_->Write("merge", JsonObject()
                               .Add("node_a", d->node_a)
                               .Add("node_b", d->node_b)
                               .Add("weight", d->weight)
                               .Add("keyframe_pairs", static_cast<int>(d->overlaps.size()))
                               .Add("inlier_points", d->inlier_points)
                               .Add("receiver", d->receiver)
                               .Add("map_a_from_map_b", d->map_a_from_map_b)
                               .AddRaw("timestamps_a", times_a)
                               .AddRaw("timestamps_b", times_b)
                               .AddRaw("pairs", pairs));
  }
  return out;
}

}  // namespace dslam::mnode
