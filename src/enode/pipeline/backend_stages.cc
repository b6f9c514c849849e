#include "enode/pipeline/backend_stages.h"

#include <algorithm>

#include "common/core/logging.h"
#include "enode/constraint_search/direct_refinement.h"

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
      if (window_edges_) fk->window_related.clear();
      common::Result<std::vector<FoundConstraint>> found =
          index_->AddAndConstrain(fk->keyframe, search_, fk->window_related);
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
    out_->Push(OptimisationInput(std::move(*fk)));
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
  while (std::optional<OptimisationInput> input = in_->Pop())
    std::visit([this](auto& item) { Handle(item); }, *input);
  if (dirty_) Optimise();
}

void OptimisationStage::Handle(FinishedKeyframe& fk) {
  std::shared_ptr<const common::Keyframe> kf = fk.keyframe;
  const int parts_before = parts_.NumParts();
  const common::Sim3d pose = parts_.AddVertex(
      kf->id, kf->map_from_kf,
      fk.edge_from_previous ? std::optional<common::KeyframeId>(fk.edge_from_previous->from) : std::nullopt);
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
  keyframes_[kf->id] = kf;
  if (fk.edge_from_previous) {
    common::PoseGraphEdge e = *fk.edge_from_previous;
    // Tracking's information is symmetric only up to rounding; keep it positive definite
    // even for weakly constrained frames.
    e.information = 0.5 * (e.information + e.information.transpose()).eval();
    for (int i = 0; i < 7; ++i) e.information(i, i) += 1e-3;
    graph_.edges.push_back(e);
  }
  recorder_->AddKeyframe(kf);
  if (parts_.NumParts() > 1) recorder_->SetDetached(parts_.Detached());
  for (const common::PoseGraphEdge& e : fk.extra_edges) AddConstraint(e);
  Journal(kf.get());
  if (sinks_.on_keyframe) sinks_.on_keyframe(kf);
  if (dirty_) Optimise();
}

void OptimisationStage::Handle(const common::LoopClosureCommand& lc) {
  const uint32_t node = graph_.node;
  if (common::MapOwner(lc.a.node) != node || common::MapOwner(lc.b.node) != node) {
    DSLAM_LOG(WARNING, "optimisation") << "loop closure for other nodes' keyframes ignored";
    return;
  }
  for (const common::PoseGraphEdge& e : graph_.edges)
    if ((e.from == lc.a && e.to == lc.b) || (e.from == lc.b && e.to == lc.a)) {
      DSLAM_LOG(INFO, "optimisation") << "loop closure " << lc.a.ToString() << " - " << lc.b.ToString()
                                      << " already in the pose graph: ignored";
      return;
    }
  common::PoseGraphEdge e;
  e.from = lc.a;
  e.to = lc.b;
  e.from_from_to = lc.a_from_b;
  e.information = common::FeatureEdgeInformation(lc.inliers);
  RefineLoopEdge(&e);
  DSLAM_LOG(INFO, "optimisation") << "loop closure " << lc.a.ToString() << " - " << lc.b.ToString()
                                  << " (" << lc.inliers << " inliers) inserted";
  ++loop_closures_applied_;
  AddConstraint(e);
  Optimise();
}

void OptimisationStage::RefineLoopEdge(common::PoseGraphEdge* edge) const {
  const auto a = keyframes_.find(edge->from), b = keyframes_.find(edge->to);
  if (a == keyframes_.end() || b == keyframes_.end()) return;
  const std::optional<DirectRefinement> d =
      RefineConstraintDirect(*a->second, *b->second, edge->from_from_to, DirectRefinementOptions());
  if (!d) {
    DSLAM_LOG(INFO, "optimisation") << "loop closure " << edge->from.ToString() << " - " << edge->to.ToString()
                                    << ": direct alignment does not confirm it; kept with its feature weight";
    return;
  }
  // As strong as the enode's own constraints (constraint_search): the alignment's Hessian.
  const double feature_scale_information = edge->information(6, 6);
  edge->from_from_to = d->from_from_to;
  edge->information.setZero();
  edge->information.topLeftCorner<6, 6>() = d->information;
  edge->information(6, 6) = d->scale_information > 0 ? d->scale_information : feature_scale_information;
  DSLAM_LOG(INFO, "optimisation") << "loop closure " << edge->from.ToString() << " - " << edge->to.ToString()
                                  << " refined by direct alignment (good " << d->good_fraction << ")";
}

void OptimisationStage::Handle(const PeerGraph& peers) {
  peers_ = peers.graph;
  SolvePeers();
}

void OptimisationStage::SolvePeers() {
  if (!peers_ || peers_->vertices.empty() || graph_.vertices.empty()) return;
  common::PoseGraph joined = graph_;
  for (common::PoseGraphVertex v : peers_->vertices) {
    if (auto it = peer_poses_.find(v.id); it != peer_poses_.end()) v.map_from_kf = it->second;
    joined.vertices.push_back(v);
  }
  joined.edges.insert(joined.edges.end(), peers_->edges.begin(), peers_->edges.end());
  PoseGraphOptimiserOptions options = options_;
  options.fixed.clear();
  for (const common::PoseGraphVertex& v : graph_.vertices) options.fixed.push_back(v.id);
  common::Result<PoseGraphOptimisationResult> res = OptimisePoseGraph(joined, options);
  if (!res.ok()) {
    DSLAM_LOG(WARNING, "optimisation") << "joined pose graph not optimised: " << res.message();
    return;
  }
  std::vector<common::PoseGraphVertex> peer_vertices(res->vertices.begin() + graph_.vertices.size(),
                                                     res->vertices.end());
  for (const common::PoseGraphVertex& v : peer_vertices) peer_poses_[v.id] = v.map_from_kf;
  DSLAM_VLOG(1, "optimisation") << "joined graph: " << joined.vertices.size() << " keyframes, "
                                << res->summary.edges_used << " edges";
  if (sinks_.on_peer_poses) sinks_.on_peer_poses(std::move(peer_vertices));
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
  if (sinks_.on_optimised) sinks_.on_optimised(std::make_shared<const common::PoseGraph>(graph_));
  DSLAM_LOG(INFO, "optimisation") << "pose graph revision " << graph_.revision << ": "
                                  << graph_.vertices.size() << " keyframes, "
                                  << res->summary.edges_used << " edges";
  SolvePeers();  // the peers follow the own map
}

}  // namespace dslam::enode
