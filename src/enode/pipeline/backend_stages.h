// The constraint-search and optimisation threads of the enode.
// Constraint search: computes each finished keyframe's features (common/features, at
// confident-depth pixels), finds its Sim(3) constraints to neighbouring keyframes and
// loop-closure candidates (MapIndex, shared with tracking for relocalisation) and forwards
// it with them. Optimisation: owns the pose graph (odometry
// edges from mapping plus any extra constraints), runs the Sim(3) pose-graph optimiser
// (enode/optimisation) when a non-odometry constraint arrives and at the end, and publishes
// the keyframe poses to the run recorder. Sub-maps started after tracking losses are parts
// of the graph with their own frame until a constraint joins them (PoseGraphParts).
#pragma once

#include <functional>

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
  // `index` may be null (features only); `search` = look for constraints (else only index).
  ConstraintSearchStage(common::FeatureExtractionOptions features, MapIndex* index, bool search,
                        common::BoundedQueue<FinishedKeyframe>* in,
                        common::BoundedQueue<FinishedKeyframe>* out)
      : features_(features), index_(index), search_(search), in_(in), out_(out) {}
  // Until `in` is closed. The app closes `out` (other producers may still push to it).
  void Run();
  // After Run: constraints forwarded (neighbours and loop closures) and loop closures alone.
  int constraints() const { return constraints_; }
  int loop_closures() const { return loop_closures_; }

 private:
  common::FeatureExtractionOptions features_;
  MapIndex* index_;
  bool search_;
  common::BoundedQueue<FinishedKeyframe>* in_;
  common::BoundedQueue<FinishedKeyframe>* out_;
  int failures_logged_ = 0;
  int constraints_ = 0;
  int loop_closures_ = 0;
};

class OptimisationStage {
 public:
  // Optional sinks (the collaboration thread): every keyframe once it is in the graph, and
  // the graph after every optimisation.
  using KeyframeSink = std::function<void(std::shared_ptr<const common::Keyframe>)>;
  using GraphSink = std::function<void(const common::PoseGraph&)>;

  OptimisationStage(uint32_t node_id, PoseGraphOptimiserOptions options,
                    common::BoundedQueue<FinishedKeyframe>* in, RunRecorder* recorder,
                    KeyframeSink on_keyframe = nullptr, GraphSink on_optimised = nullptr)
      : options_(options),
        in_(in),
        recorder_(recorder),
        on_keyframe_(std::move(on_keyframe)),
        on_optimised_(std::move(on_optimised)) {
    graph_.node = node_id;
  }
  // Before Run: starts from a loaded graph (vertices, edges, revision) instead of an empty
  // one; its node must be this node's.
  void Restore(common::PoseGraph graph) {
    graph.node = graph_.node;
    graph_ = std::move(graph);
    parts_.Seed(graph_);
  }
  // Before Run: every keyframe and the graph after it, and the graph after every
  // optimisation, are written to `journal` before the sinks see them (--save-map: a node
  // killed mid-run still has every keyframe it sent).
  void SetJournal(common::MapJournal* journal) { journal_ = journal; }
  // Until `in` is closed.
  void Run();
  // After Run (or before it): the graph, with the optimised poses.
  const common::PoseGraph& graph() const { return graph_; }

 private:
  void Optimise();
  void Journal(const common::Keyframe* keyframe);
  // Adds a constraint; one that links two parts (a sub-map and the rest) joins them first.
  void AddConstraint(common::PoseGraphEdge edge);

  PoseGraphOptimiserOptions options_;
  common::BoundedQueue<FinishedKeyframe>* in_;
  RunRecorder* recorder_;
  KeyframeSink on_keyframe_;
  GraphSink on_optimised_;
  common::PoseGraph graph_;  // optimisation-thread state
  PoseGraphParts parts_;     // which vertices share a frame (sub-maps)
  bool dirty_ = false;       // extra constraints since the last optimisation
  common::MapJournal* journal_ = nullptr;
  bool journal_failed_ = false;  // logged once; the run goes on without it
};

}  // namespace dslam::enode
