#include "mnode/commands/command_planner.h"

#include "common/core/logging.h"

namespace dslam::mnode {

CommandPlanner::CommandPlanner(FusionGraphOptions options, EventLog* log)
    : graph_(options), log_(log) {}

void CommandPlanner::SetNodeAddress(uint32_t node, const std::string& address) {
  addresses_[node] = address;
  graph_.AddNode(node);
}

void CommandPlanner::SetNodeSize(uint32_t node, int keyframes) { graph_.SetNodeSize(node, keyframes); }

common::MergeCommand CommandPlanner::MakeMergeCommand(const MergeDecision& d, bool for_a) const {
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
    k.own_from_peer = for_a ? o.a_from_b : o.a_from_b.Inverse();
    k.inliers = o.inliers;
    c.correspondences.push_back(k);
  }
  c.send_map = d.receiver != own;
  return c;
}

std::vector<OutgoingCommand> CommandPlanner::OnOverlaps(const std::vector<DetectedOverlap>& overlaps,
                                                        const FusionGraph::PoseLookup& poses) {
  std::vector<OutgoingCommand> out;
  for (const auto& o : overlaps) {
    if (o.same_node()) {
      if (!loops_.insert(LoopKey(o.query, o.match)).second) continue;
      common::LoopClosureCommand c{o.query, o.match, o.query_from_match, o.inliers};
      out.push_back({o.query.node, c});
      ++loops_issued_;
      DSLAM_LOG(INFO, "commands") << "loop closure " << o.query.ToString() << " <-> "
                                  << o.match.ToString() << " (" << o.inliers << " inliers)";
      if (log_)
        log_->Write("loop_closure", JsonObject()
                                        .Add("node", o.query.node)
                                        .Add("a", o.query.ToString())
                                        .Add("b", o.match.ToString())
                                        .Add("matches", o.matches)
                                        .Add("inliers", o.inliers)
                                        .Add("a_from_b", o.query_from_match));
      continue;
    }
    KeyframeOverlap k;
    k.a = o.query;
    k.b = o.match;
    k.a_from_b = o.query_from_match;
    k.inliers = o.inliers;
    k.matches = o.matches;
    k.points_in_a = o.points_in_query;
    k.points_in_b = o.points_in_match;
    k.sigma_a = o.depth_sigma_query;
    k.sigma_b = o.depth_sigma_match;
    graph_.AddOverlap(std::move(k));
    DSLAM_VLOG(1, "commands") << "overlap " << o.query.ToString() << " ~ " << o.match.ToString()
                              << ": c = " << graph_.Weight(o.query.node, o.match.node);
    if (log_)
      log_->Write("overlap", JsonObject()
                                 .Add("a", o.query.ToString())
                                 .Add("b", o.match.ToString())
                                 .Add("matches", o.matches)
                                 .Add("inliers", o.inliers)
                                 .Add("weight", graph_.Weight(o.query.node, o.match.node)));
  }
  while (auto d = graph_.NextMerge(poses)) {
    ++merges_issued_;
    out.push_back({d->node_a, MakeMergeCommand(*d, true)});
    out.push_back({d->node_b, MakeMergeCommand(*d, false)});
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
