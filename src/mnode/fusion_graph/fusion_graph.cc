#include "mnode/fusion_graph/fusion_graph.h"

#include <algorithm>
#include <cmath>

#include "common/geometry/ray_sim3.h"
#include "common/geometry/umeyama.h"

namespace dslam::mnode {

using common::Sim3d;

common::Status FusionGraphOptions::Check() const {
  if (merge_threshold < 0) return common::Status::Error("merge threshold must be >= 0");
  if (!(refit_median_factor > 1)) return common::Status::Error("refit factor must be > 1");
  if (young_keyframes < 0) return common::Status::Error("young keyframes must be >= 0");
  if (!(young_fallback_factor >= 1)) return common::Status::Error("young fallback factor must be >= 1");
  if (!(min_sigma_fraction > 0 && min_sigma_fraction <= 1))
    return common::Status::Error("min sigma fraction must be in (0, 1]");
  return common::Status::Ok();
}

FusionGraph::FusionGraph(FusionGraphOptions options) : options_(options) {}

void FusionGraph::AddNode(uint32_t node) {
  node_size_.emplace(node, 0);
}

void FusionGraph::SetNodeSize(uint32_t node, int keyframes) {
  AddNode(node);
  node_size_[node] = keyframes;
}

bool FusionGraph::Joined(uint32_t a, uint32_t b) const { return groups_.Same(a, b); }

void FusionGraph::AddOverlap(KeyframeOverlap overlap) {
  const uint32_t a = overlap.vertex_a ? overlap.vertex_a : overlap.a.node;
  const uint32_t b = overlap.vertex_b ? overlap.vertex_b : overlap.b.node;
  if (a == b) return;
  AddNode(a);
  AddNode(b);
  // Store with the smaller node id as side a.
  if (a > b) {
    std::swap(overlap.a, overlap.b);
    overlap.a_from_b = overlap.a_from_b.Inverse();
    std::swap(overlap.points_in_a, overlap.points_in_b);
    std::swap(overlap.sigma_a, overlap.sigma_b);
    std::swap(overlap.vertex_a, overlap.vertex_b);
  }
  const Key key = MakeKey(a, b);
  weight_[key] += overlap.matches;
  if (!IsYoung(overlap)) mature_weight_[key] += overlap.matches;
  overlaps_[key].push_back(std::move(overlap));
}

bool FusionGraph::IsYoung(const KeyframeOverlap& o) const {
  return static_cast<int>(o.a.local) < options_.young_keyframes ||
         static_cast<int>(o.b.local) < options_.young_keyframes;
}

int FusionGraph::MatureWeight(uint32_t a, uint32_t b) const {
  auto it = mature_weight_.find(MakeKey(a, b));
  return it == mature_weight_.end() ? 0 : it->second;
}

int FusionGraph::Weight(uint32_t a, uint32_t b) const {
  auto it = weight_.find(MakeKey(a, b));
  return it == weight_.end() ? 0 : it->second;
}

std::vector<std::pair<uint32_t, uint32_t>> FusionGraph::Edges() const {
  std::vector<std::pair<uint32_t, uint32_t>> out;
  for (const auto& [key, w] : weight_) out.push_back(key);
  return out;
}

void FusionGraph::MarkMerged(uint32_t a, uint32_t b) {
  AddNode(a);
  AddNode(b);
  merged_.insert(MakeKey(a, b));
  groups_.Join(a, b);
}

std::optional<Sim3d> FusionGraph::EstimateMapTransform(const std::vector<KeyframeOverlap>& overlaps,
                                                       const PoseLookup& poses,
                                                       int* inlier_points) const {
  // All inlier point pairs in map coordinates (x_in_map_a, x_in_map_b) with their depth
  // standard deviations in each map's units (0 = unknown).
  std::vector<Eigen::Vector3d> in_a, in_b;
  std::vector<double> sigma_a, sigma_b;
  std::vector<common::RayPointPair> rays;  // the same pairs, in their keyframes
  for (const auto& o : overlaps) {
    const auto pose_a = poses(o.a);
    const auto pose_b = poses(o.b);
    if (!pose_a || !pose_b) continue;
    for (size_t k = 0; k < o.points_in_a.size() && k < o.points_in_b.size(); ++k) {
      const common::RayPointPair& ray =
          rays.emplace_back(common::RayPointPair{*pose_a, *pose_b, o.points_in_a[k], o.points_in_b[k],
                                                 k < o.sigma_a.size() ? o.sigma_a[k] : 0.0,
                                                 k < o.sigma_b.size() ? o.sigma_b[k] : 0.0,
                                                 o.bearing_a, o.bearing_b});
      in_a.push_back(*pose_a * ray.in_kf_a);
      in_b.push_back(*pose_b * ray.in_kf_b);
      sigma_a.push_back(pose_a->scale * ray.sigma_a);
      sigma_b.push_back(pose_b->scale * ray.sigma_b);
    }
  }
  if (in_a.size() < 3) return std::nullopt;
  auto fit = common::AlignUmeyama(in_b, in_a, true);  // map_a_from_map_b
  if (!fit.ok()) return std::nullopt;
  Sim3d estimate = *fit;

  // Unknown deviations take the median of the known ones (all unknown: equal weights); a
  // floor keeps a few overconfident pixels from carrying the fit.
  auto fill = [this](std::vector<double>* s) {
    std::vector<double> known;
    for (double v : *s)
      if (v > 0.0) known.push_back(v);
    if (known.empty()) return;
    std::nth_element(known.begin(), known.begin() + known.size() / 2, known.end());
    const double median = known[known.size() / 2];
    for (double& v : *s) v = std::max(v > 0.0 ? v : median, options_.min_sigma_fraction * median);
  };
  fill(&sigma_a);
  fill(&sigma_b);
  auto weight = [&](size_t i) {
    const double a = sigma_a[i], b = estimate.scale * sigma_b[i];
    const double var = a * a + b * b;
    return var > 0.0 ? 1.0 / var : 1.0;
  };

  // Rounds of refitting, weighted, on the points that agree (keyframe poses drift, some
  // overlaps are worse than others): a pair is kept while its error is within
  // refit_median_factor x the median of the errors, each measured in its own sigmas.
  std::vector<char> kept(in_a.size(), 1);
  for (int round = 0; round < 3; ++round) {
    std::vector<double> err(in_a.size());
    for (size_t i = 0; i < in_a.size(); ++i)
      err[i] = (estimate * in_b[i] - in_a[i]).norm() * std::sqrt(weight(i));
    std::vector<double> sorted = err;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double bound = std::max(options_.refit_median_factor * sorted[sorted.size() / 2], 1e-12);
    std::vector<Eigen::Vector3d> ka, kb;
    std::vector<double> w;
    for (size_t i = 0; i < in_a.size(); ++i)
      if ((kept[i] = err[i] <= bound)) {
        ka.push_back(in_a[i]);
        kb.push_back(in_b[i]);
        w.push_back(weight(i));
      }
    auto refit = common::AlignUmeyamaWeighted(kb, ka, w, true);
    if (!refit.ok()) break;
    estimate = *refit;
    *inlier_points = static_cast<int>(ka.size());
  }
  if (*inlier_points == 0) *inlier_points = static_cast<int>(in_a.size());
  if (!options_.ray_refit) return estimate;
  // Then the kept points weighed by their uncertainty along and across their keyframes'
  // rays: depth errors, the largest part of a point's, tilt a 3D fit (common/geometry/ray_sim3.h).
  std::vector<common::RayPointPair> agreeing;
  for (size_t i = 0; i < rays.size(); ++i)
    if (kept[i]) agreeing.push_back(rays[i]);
  common::RayRefineOptions refine;
  refine.min_sigma_fraction = options_.min_sigma_fraction;
  if (auto refined = common::RefineSim3OnRays(agreeing, estimate, refine); refined.ok()) estimate = *refined;
  return estimate;
}

std::optional<Sim3d> FusionGraph::MapTransform(uint32_t a, uint32_t b, const PoseLookup& poses) const {
  const auto it = overlaps_.find(MakeKey(a, b));
  if (it == overlaps_.end()) return std::nullopt;
  std::vector<KeyframeOverlap> mature;
  for (const KeyframeOverlap& o : it->second)
    if (!IsYoung(o)) mature.push_back(o);
  int inliers = 0;
  std::optional<Sim3d> t = EstimateMapTransform(mature, poses, &inliers);
  if (!t) t = EstimateMapTransform(it->second, poses, &inliers);
  if (!t) return std::nullopt;
  return a < b ? *t : t->Inverse();  // stored with the smaller id as side a
}

std::optional<MergeDecision> FusionGraph::NextMerge(const PoseLookup& poses) {
  // An edge is decided on its mature weight (overlaps without young keyframes), or on its
  // whole weight once that exceeds young_fallback_factor x m (maps that overlap only where
  // one of them started).
  struct Candidate {
    int weight;
    Key key;
    bool mature_only;
  };
  std::vector<Candidate> candidates;
  for (const auto& [key, w] : weight_) {
    if (merged_.count(key) || Joined(key.first, key.second)) continue;
    const int mature = MatureWeight(key.first, key.second);
    if (mature > options_.merge_threshold)
      candidates.push_back({mature, key, true});
    else if (w > options_.young_fallback_factor * options_.merge_threshold)
      candidates.push_back({w, key, false});
  }
  // Heaviest first; ties by node ids for determinism.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return x.weight != y.weight ? x.weight > y.weight : x.key < y.key;
  });
  for (const Candidate& c : candidates) {
    MergeDecision d;
    d.node_a = c.key.first;
    d.node_b = c.key.second;
    d.weight = c.weight;
    for (const KeyframeOverlap& o : overlaps_[c.key])
      if (!c.mature_only || !IsYoung(o)) d.overlaps.push_back(o);
    auto transform = EstimateMapTransform(d.overlaps, poses, &d.inlier_points);
    if (!transform) continue;
    d.map_a_from_map_b = *transform;
    d.receiver = node_size_[c.key.first] >= node_size_[c.key.second] ? c.key.first : c.key.second;
    MarkMerged(c.key.first, c.key.second);
    return d;
  }
  return std::nullopt;
}

}  // namespace dslam::mnode
