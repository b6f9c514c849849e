#include "enode/pipeline/backend_stages.h"

#include "common/core/logging.h"

namespace dslam::enode {

void ConstraintSearchStage::Run() {
  while (std::optional<FinishedKeyframe> fk = in_->Pop()) {
    const common::Status st = common::ExtractKeyframeFeatures(features_, fk->keyframe.get());
    if (!st.ok() && failures_logged_++ < 5)
      DSLAM_LOG(WARNING, "constraint_search")
          << "keyframe " << fk->keyframe->id.ToString() << ": no features: " << st.message();
    DSLAM_VLOG(1, "constraint_search") << "keyframe " << fk->keyframe->id.ToString() << ": "
                                       << fk->keyframe->features.size() << " features";
    if (index_) {
      common::Result<std::vector<FoundConstraint>> found =
          index_->AddAndConstrain(fk->keyframe, search_);
      if (!found.ok()) {
        if (failures_logged_++ < 5)
          DSLAM_LOG(WARNING, "constraint_search")
              << "keyframe " << fk->keyframe->id.ToString() << ": " << found.message();
      } else {
        for (const FoundConstraint& c : *found) {
          // The odometry edge already links a keyframe to its predecessor.
          if (fk->edge_from_previous && c.edge.to == fk->edge_from_previous->from) continue;
          fk->extra_edges.push_back(c.edge);
          if (c.kind == ConstraintKind::kLoopClosure) ++loop_closures_;
          ++constraints_;
        }
      }
    }
    out_->Push(std::move(*fk));
  }
}

void OptimisationStage::AddConstraint(common::PoseGraphEdge e) {
  e.information = 0.5 * (e.information + e.information.transpose()).eval();
  if (const std::optional<uint32_t> moved = parts_.Join(e, &graph_)) {
    DSLAM_LOG(INFO, "optimisation") << "map " << common::MapName(*moved) << " joined map "
                                    << common::MapName(*parts_.PartMap(e.from)) << " by the edge "
                                    << e.from.ToString() << " - " << e.to.ToString() << "; "
                                    << parts_.NumParts() << " part(s) left";
    recorder_->AddSubmapJoin();
    for (const common::PoseGraphVertex& v : graph_.vertices) recorder_->SetKeyframePose(v.id, v.map_from_kf);
    recorder_->SetDetached(parts_.Detached());
  }
  graph_.edges.push_back(e);
  dirty_ = true;
}

void OptimisationStage::Run() {
  while (std::optional<FinishedKeyframe> fk = in_->Pop()) {
    if (!fk->keyframe) {  // constraints only (e.g. a loop closure ordered by the mnode)
      for (const common::PoseGraphEdge& e : fk->extra_edges) AddConstraint(e);
      if (!fk->extra_edges.empty()) Optimise();
      continue;
    }
    std::shared_ptr<const common::Keyframe> kf = fk->keyframe;
    const int parts_before = parts_.NumParts();
    const common::Sim3d pose = parts_.AddVertex(
        kf->id, kf->map_from_kf,
        fk->edge_from_previous ? std::optional<common::KeyframeId>(fk->edge_from_previous->from) : std::nullopt);
    if (parts_.NumParts() > parts_before && parts_before > 0)
      DSLAM_LOG(INFO, "optimisation") << "keyframe " << kf->id.ToString() << " starts a new part of the "
                                      << "pose graph (" << parts_.NumParts() << " parts)";
    if (!(pose.translation == kf->map_from_kf.translation && pose.rotation.coeffs() == kf->map_from_kf.rotation.coeffs() &&
          pose.scale == kf->map_from_kf.scale)) {
      // A joined sub-map: mapping chains this pose in the sub-map's old frame.
      auto moved = std::make_shared<common::Keyframe>(*kf);  // images shared, not copied
      moved->map_from_kf = pose;
      kf = std::move(moved);
    }
    graph_.vertices.push_back({kf->id, pose});
    if (fk->edge_from_previous) {
      common::PoseGraphEdge e = *fk->edge_from_previous;
      // Tracking's information is symmetric only up to rounding; keep it positive definite
      // even for weakly constrained frames.
      e.information = 0.5 * (e.information + e.information.transpose()).eval();
      for (int i = 0; i < 7; ++i) e.information(i, i) += 1e-3;
      graph_.edges.push_back(e);
    }
    recorder_->AddKeyframe(kf);
    if (parts_.NumParts() > 1) recorder_->SetDetached(parts_.Detached());
    for (const common::PoseGraphEdge& e : fk->extra_edges) AddConstraint(e);
    Journal(kf.get());
    if (on_keyframe_) on_keyframe_(kf);
    if (dirty_) Optimise();
  }
  if (dirty_) Optimise();
}

void OptimisationStage::Journal(const common::Keyframe* keyframe) {
  if (!journal_ || journal_failed_) return;
  // The keyframe and the graph that places it: one write and one sync.
  const common::Status s = keyframe ? journal_->Append(*keyframe, graph_) : journal_->Append(graph_);
  if (s.ok()) return;
  journal_failed_ = true;
  DSLAM_LOG(ERROR, "optimisation") << "map journal: " << s.message()
                                   << "; the run goes on, but a crash now loses the map since the start";
}

void OptimisationStage::Optimise() {
  dirty_ = false;
  PoseGraphOptimiserOptions options = options_;
  // One fixed vertex per part: a sub-map not joined yet keeps its own frame.
  if (parts_.NumParts() > 1) options.fixed = parts_.Anchors();
  common::Result<PoseGraphOptimisationResult> res = OptimisePoseGraph(graph_, options);
  if (!res.ok()) {
    DSLAM_LOG(WARNING, "optimisation") << "pose graph optimisation failed: " << res.message();
    return;
  }
  graph_.vertices = res->vertices;
  ++graph_.revision;
  for (const common::PoseGraphVertex& v : graph_.vertices)
    recorder_->SetKeyframePose(v.id, v.map_from_kf);
  Journal(nullptr);
  if (on_optimised_) on_optimised_(graph_);
  DSLAM_LOG(INFO, "optimisation") << "pose graph revision " << graph_.revision << ": "
                                  << graph_.vertices.size() << " keyframes, "
                                  << res->summary.edges_used << " edges";
}

}  // namespace dslam::enode
