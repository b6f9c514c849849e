// The constraint-search and optimisation threads of the enode.
// Constraint search: computes each finished keyframe's features (common/features, at
// confident-depth pixels), finds its Sim(3) constraints to neighbouring keyframes and
// loop-closure candidates (MapIndex, shared with tracking for relocalisation) and forwards
// it with them. Optimisation: owns the pose graph (odometry
// edges from mapping plus any extra constraints: its own, and loop closures the mnode
// found), runs the Sim(3) pose-graph optimiser (enode/optimisation) when a non-odometry
// constraint arrives and at the end, and publishes the keyframe poses to the run recorder.
// Sub-maps started after tracking losses are parts of the graph with their own frame until
// a constraint joins them (PoseGraphParts). After a merge it also solves the joined graph
// (the peers' part from the collaboration thread, the own keyframes fixed): the one thread
// that writes every pose graph of the node (DESIGN.md).
#pragma once

#include <functional>
#include <map>
#include <memory>

#include "common/concurrency/bounded_queue.h"
#include "common/features/feature_extraction.h"
#include "common/map/map_types.h"
#include "common/wire/map_file.h"
#include "enode/constraint_search/map_index.h"
#include "enode/optimisation/pose_graph_optimiser.h"
#include "enode/optimisation/pose_graph_parts.h"
#include "enode/pipeline/messages.h"
#include "enode/pipeline/run_recorder.h"

namespace dslam::enode {

class ConstraintSearchStage {
 public:
  // `index` may be null (features only); `search` = look for constraints (else only index);
  // `window_edges` = also to the keyframes the local window related the keyframe with
  // (FinishedKeyframe::window_related; by default none: the window measured those).
  ConstraintSearchStage(common::FeatureExtractionOptions features, MapIndex* index, bool search,
                        bool window_edges, common::BoundedQueue<FinishedKeyframe>* in,
                        common::BoundedQueue<OptimisationInput>* out)
      : features_(features), index_(index), search_(search), window_edges_(window_edges),
        in_(in), out_(out) {}
  // Until `in` is closed. The app closes `out` (other producers may still push to it).
  void Run();
  // After Run: constraints forwarded (neighbours and loop closures) and loop closures alone.
  int constraints() const { return constraints_; }
  int loop_closures() const { return loop_closures_; }

 private:
  common::FeatureExtractionOptions features_;
  MapIndex* index_;
  bool search_;
  bool window_edges_;
  common::BoundedQueue<FinishedKeyframe>* in_;
  common::BoundedQueue<OptimisationInput>* out_;
  int failures_logged_ = 0;
  int constraints_ = 0;
  int loop_closures_ = 0;
};

class OptimisationStage {
 public:
  // Optional sinks (the collaboration thread): every keyframe once it is in the graph, the
  // graph after every optimisation, and the merged peers' keyframe poses (in this node's
  // frame) after every solve of the joined graph.
  using KeyframeSink = std::function<void(std::shared_ptr<const common::Keyframe>)>;
  using GraphSink = std::function<void(std::shared_ptr<const common::PoseGraph>)>;
  using PeerPoseSink = std::function<void(std::vector<common::PoseGraphVertex>)>;
  struct Sinks {
    KeyframeSink on_keyframe;
    GraphSink on_optimised;
    PeerPoseSink on_peer_poses;
  };

  OptimisationStage(uint32_t node_id, PoseGraphOptimiserOptions options,
                    common::BoundedQueue<OptimisationInput>* in, RunRecorder* recorder,
                    Sinks sinks = {})
      : options_(options), in_(in), recorder_(recorder), sinks_(std::move(sinks)) {
    graph_.node = node_id;
  }
  // Before Run: starts from a loaded graph (vertices, edges, revision) and its keyframes
  // instead of an empty one; its node must be this node's.
  void Restore(common::PoseGraph graph, const std::vector<common::KeyframePtr>& keyframes) {
    graph.node = graph_.node;
    graph_ = std::move(graph);
    parts_.Seed(graph_);
    for (const common::KeyframePtr& kf : keyframes) keyframes_[kf->id] = kf;
  }
  // Before Run: every keyframe and the graph after it, and the graph after every
  // optimisation, are written to `journal` before the sinks see them (--save-map: a node
  // killed mid-run still has every keyframe it sent).
  void SetJournal(common::MapJournal* journal) { journal_ = journal; }
  // Until `in` is closed.
  void Run();
  // After Run (or before it): the graph, with the optimised poses.
  const common::PoseGraph& graph() const { return graph_; }
  // After Run: loop closures from the mnode that entered the graph.
  int loop_closures_applied() const { return loop_closures_applied_; }

 private:
  void Handle(FinishedKeyframe& fk);
  void Handle(const common::LoopClosureCommand& command);
  void Handle(const PeerGraph& peers);
  void Optimise();
  // The joined graph (own graph + peers_) with every own keyframe fixed; the peers' new
  // poses go to on_peer_poses.
  void SolvePeers();
  void Journal(const common::Keyframe* keyframe);
  // Adds a constraint; one that links two parts (a sub-map and the rest) joins them first.
  void AddConstraint(common::PoseGraphEdge edge);
  // A loop closure from the mnode, refined by direct alignment when it confirms it.
  void RefineLoopEdge(common::PoseGraphEdge* edge) const;

  PoseGraphOptimiserOptions options_;
  common::BoundedQueue<OptimisationInput>* in_;
  RunRecorder* recorder_;
  Sinks sinks_;
  // Optimisation-thread state:
  common::PoseGraph graph_;
  PoseGraphParts parts_;     // which vertices share a frame (sub-maps)
  std::map<common::KeyframeId, common::KeyframePtr> keyframes_;  // for loop refinement
  bool dirty_ = false;       // extra constraints since the last optimisation
  std::shared_ptr<const common::PoseGraph> peers_;  // latest PeerGraph; null before a merge
  // The peers' poses from the last joined solve: the next solve starts from them.
  std::map<common::KeyframeId, common::Sim3d> peer_poses_;
  int loop_closures_applied_ = 0;
  common::MapJournal* journal_ = nullptr;
  bool journal_failed_ = false;  // logged once; the run goes on without it
};

}  // namespace dslam::enode
