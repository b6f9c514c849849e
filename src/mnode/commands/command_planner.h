// Turns detected overlaps into commands (DESIGN.md, "command issuing"): a loop closure
// within one node is sent to that node once per keyframe pair; overlaps between nodes feed
// the fusion graph, and when it decides a merge both nodes get a merge command (relative
// Sim(3), the keyframe correspondences behind it, the peer's address; the lighter map is
// sent to the heavier node). After the merge, each new verified pair between the merged
// maps goes to both nodes as a loop closure across maps (once per keyframe pair), an edge of
// their joined graphs, carrying the maps' transform refitted on all their pairs; when the
// refit moves, every pair sent before goes again with the new transform (the node keeps the
// latest edge of each pair). Every decision is written to the event log.
//
// Sub-maps (a node's fresh map after a tracking loss it could not recover from, map id
// common::SubmapId): each is a fusion-graph vertex of its own. An overlap between two maps
// of one node is a loop closure, sent to that node, which joins the two maps with it. The
// planner learns of a join from the node's pose graph (an edge between two of its maps);
// from then on the sub-map's overlaps with other nodes count for the node's first map.
// Until then they wait: a merge transform is only meaningful in one frame.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "common/core/union_find.h"
#include "common/map/map_types.h"
#include "mnode/commands/event_log.h"
#include "mnode/fusion_graph/fusion_graph.h"
#include "mnode/overlap_detection/overlap_detector.h"

namespace dslam::mnode {

struct OutgoingCommand {
  uint32_t to_node = 0;
  std::variant<common::LoopClosureCommand, common::MergeCommand> command;
};

class CommandPlanner {
 public:
  CommandPlanner(FusionGraphOptions options, EventLog* log);

  // Address where a node accepts peer-to-peer map-merge connections (from its hello, on
  // every connection). Returns the merges issued to that node, to be delivered again (it
  // may have restarted), and, when its address changed, those issued to its peers.
  std::vector<OutgoingCommand> SetNodeAddress(uint32_t node, const std::string& address);
  void SetNodeSize(uint32_t node, int keyframes);
  // Recorded time of a keyframe, written into merge events (for scoring merges).
  void SetTimestampLookup(std::function<std::optional<double>(common::KeyframeId)> lookup) {
    timestamp_of_ = std::move(lookup);
  }

  // Persists a merge as it is decided, before its event is written and its commands are
  // returned (a failure is logged; the commands still go out).
  void SetMergeRecorder(
      std::function<common::Status(const OutgoingCommand&, const OutgoingCommand&)> record) {
    record_merge_ = std::move(record);
  }

  std::vector<OutgoingCommand> OnOverlaps(const std::vector<DetectedOverlap>& overlaps,
                                          const FusionGraph::PoseLookup& poses);
  // A keyframe arrived (announces a new sub-map once).
  void OnKeyframe(common::KeyframeId id);
  // A node's pose graph: edges between two of its maps join them.
  void OnPoseGraph(const common::PoseGraph& graph);
  // The fusion-graph vertex a keyframe's overlaps with other nodes count for: its node's
  // first map (the node id) for that map and the sub-maps joined to it; none for a sub-map
  // not joined yet.
  std::optional<uint32_t> VertexOf(uint32_t map) const;

  // Restores what was decided before a restart, in this order: the overlaps found between
  // nodes (the fusion graph's evidence, as OnOverlaps adds it, without deciding anything),
  // the merges, the merge commands sent, then the loop closures sent. These pairs are never
  // ordered again, and a refit of two merged maps after the restart pools the overlaps from
  // before it and sends every pair sent before it again (not only the later ones).
  void RestoreOverlap(const DetectedOverlap& overlap);
  void RestoreMerged(uint32_t a, uint32_t b) { graph_.MarkMerged(a, b); }
  // A merge command sent before a restart: delivered again when its node connects; its
  // correspondences are pairs sent between the two maps.
  void RestoreIssuedMerge(uint32_t to_node, const common::MergeCommand& command);
  // A loop-closure command sent before a restart; between two merged maps it was one of
  // their pairs (an edge of both nodes' joined graphs).
  void RestoreLoop(common::KeyframeId a, common::KeyframeId b, int inliers = 0);

  const FusionGraph& graph() const { return graph_; }
  int merges_issued() const { return merges_issued_; }
  int loops_issued() const { return loops_issued_; }
  // Verified keyframe pairs between maps already merged, sent to both nodes as loop closures.
  int inter_map_issued() const { return inter_map_issued_; }
  // How far (degrees) the latest refit of a merge decided here has turned from the
  // decision; nullopt before any later pair.
  std::optional<double> MergeMovedDeg(uint32_t a, uint32_t b) const {
    const auto it = moved_deg_.find(FusionGraph::MakeKey(a, b));
    return it == moved_deg_.end() ? std::nullopt : std::optional<double>(it->second);
  }

 private:
  static std::pair<uint64_t, uint64_t> LoopKey(common::KeyframeId a, common::KeyframeId b) {
    return {std::min(a.Packed(), b.Packed()), std::max(a.Packed(), b.Packed())};
  }
  // The fusion-graph overlap of a verified pair between two nodes; nullopt while a sub-map
  // of either is not joined to its node's map yet.
  std::optional<KeyframeOverlap> ToKeyframeOverlap(const DetectedOverlap& o) const;
  // Records a pair sent to both nodes between two merged maps (once per pair), `first` in
  // the key's first map.
  void AddMapPair(common::KeyframeId a, common::KeyframeId b, int inliers);
  // The correspondences carry the decided map transform seen between their two keyframes
  // (PairThroughMaps), not each pair's own RANSAC estimate.
  common::MergeCommand MakeMergeCommand(const MergeDecision& d, bool for_a,
                                        const FusionGraph::PoseLookup& poses) const;
  using Key = FusionGraph::Key;
  static Key MakeKey(uint32_t a, uint32_t b) { return FusionGraph::MakeKey(a, b); }
  // map_a_from_map_b of two merged maps, refitted on their pairs so far (FusionGraph::
  // MapTransform), or the last fit while few pairs have come since; *refitted says which.
  std::optional<common::Sim3d> RefittedTransform(uint32_t a, uint32_t b, const FusionGraph::PoseLookup& poses,
                                                 bool* refitted);
  // kf_a_from_kf_b implied by map_a_from_map_b at the keyframes' latest poses.
  static std::optional<common::Sim3d> PairThroughMaps(common::KeyframeId a, common::KeyframeId b,
                                                      const common::Sim3d& map_a_from_map_b,
                                                      const FusionGraph::PoseLookup& poses);

  FusionGraph graph_;
  EventLog* log_;
  std::function<std::optional<double>(common::KeyframeId)> timestamp_of_;
  std::function<common::Status(const OutgoingCommand&, const OutgoingCommand&)> record_merge_;
  std::map<uint32_t, std::string> addresses_;
  std::vector<OutgoingCommand> issued_merges_;  // every merge command sent, for re-delivery
  // The transform of each merge decided in this process, map_a_from_map_b by (a, b), a < b.
  std::map<Key, common::Sim3d> decided_;
  // The keyframe pairs between two merged maps that went to the nodes (the decision's
  // correspondences, then each later pair), `first` in the key's first map: sent again,
  // all of them, whenever the maps' transform is refitted.
  struct MapPair {
    common::KeyframeId first, second;
    int inliers = 0;
  };
  std::map<Key, std::vector<MapPair>> map_pairs_;
  struct Refit {
    size_t overlaps = 0;  // the pair's overlaps when fitted
    common::Sim3d map_a_from_map_b;
  };
  std::map<Key, Refit> refits_;
  std::map<Key, double> moved_deg_;
  std::set<std::pair<uint64_t, uint64_t>> loops_;
  // Joins between maps of one node; a group is known by its first map (the smallest id).
  common::UnionFind<uint32_t> joined_maps_;
  std::set<uint32_t> maps_seen_;
  int merges_issued_ = 0;
  int loops_issued_ = 0;
  int inter_map_issued_ = 0;
};

}  // namespace dslam::mnode
