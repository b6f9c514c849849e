#include "mnode/fusion_graph/fusion_graph.h"

#include <algorithm>
#include <cmath>

#include "common/geometry/umeyama.h"

namespace dslam::mnode {

using common::Sim3d;

common::Status FusionGraphOptions::Check() const {
  if (merge_threshold < 0) return common::Status::Error("merge threshold must be >= 0");
  if (!(refit_median_factor > 1)) return common::Status::Error("refit factor must be > 1");
  return common::Status::Ok();
}

FusionGraph::FusionGraph(FusionGraphOptions options) : options_(options) {}

void FusionGraph::AddNode(uint32_t node) {
  if (!parent_.count(node)) parent_[node] = node;
  node_size_.emplace(node, 0);
}

void FusionGraph::SetNodeSize(uint32_t node, int keyframes) {
  AddNode(node);
  node_size_[node] = keyframes;
}

uint32_t FusionGraph::Root(uint32_t n) const {
  auto it = parent_.find(n);
  if (it == parent_.end()) return n;
  while (it->second != n) {
    const uint32_t up = it->second;
    it->second = parent_[up];  // path halving
    n = up;
    it = parent_.find(n);
  }
  return n;
}

bool FusionGraph::Joined(uint32_t a, uint32_t b) const { return Root(a) == Root(b); }

void FusionGraph::AddOverlap(KeyframeOverlap overlap) {
  const uint32_t a = overlap.a.node, b = overlap.b.node;
  if (a == b) return;
  AddNode(a);
  AddNode(b);
  // Store with the smaller node id as side a.
  if (a > b) {
    std::swap(overlap.a, overlap.b);
    overlap.a_from_b = overlap.a_from_b.Inverse();
    std::swap(overlap.points_in_a, overlap.points_in_b);
  }
  const Key key = MakeKey(a, b);
  weight_[key] += overlap.matches;
  overlaps_[key].push_back(std::move(overlap));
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
  parent_[Root(a)] = Root(b);
}

std::optional<Sim3d> FusionGraph::EstimateMapTransform(const std::vector<KeyframeOverlap>& overlaps,
                                                       const PoseLookup& poses,
                                                       int* inlier_points) const {
  // All inlier point pairs in map coordinates: x_in_map_a and x_in_map_b.
  std::vector<Eigen::Vector3d> in_a, in_b;
  for (const auto& o : overlaps) {
    const auto pose_a = poses(o.a);
    const auto pose_b = poses(o.b);
    if (!pose_a || !pose_b) continue;
    for (size_t k = 0; k < o.points_in_a.size() && k < o.points_in_b.size(); ++k) {
      in_a.push_back(*pose_a * o.points_in_a[k]);
      in_b.push_back(*pose_b * o.points_in_b[k]);
    }
  }
  if (in_a.size() < 3) return std::nullopt;
  auto fit = common::AlignUmeyama(in_b, in_a, true);  // map_a_from_map_b
  if (!fit.ok()) return std::nullopt;
  // Two rounds of refitting on the points that agree (keyframe poses drift, some overlaps
  // are worse than others).
  Sim3d estimate = *fit;
  for (int round = 0; round < 2; ++round) {
    std::vector<double> err(in_a.size());
    for (size_t i = 0; i < in_a.size(); ++i) {
      err[i] = (estimate * in_b[i] - in_a[i]).norm();
    }
    std::vector<double> sorted = err;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double bound = std::max(options_.refit_median_factor * sorted[sorted.size() / 2], 1e-9);
    std::vector<Eigen::Vector3d> ka, kb;
    for (size_t i = 0; i < in_a.size(); ++i)
      if (err[i] <= bound) {
        ka.push_back(in_a[i]);
        kb.push_back(in_b[i]);
      }
    auto refit = common::AlignUmeyama(kb, ka, true);
    if (!refit.ok()) break;
    estimate = *refit;
    *inlier_points = static_cast<int>(ka.size());
  }
  if (*inlier_points == 0) *inlier_points = static_cast<int>(in_a.size());
  return estimate;
}

std::optional<MergeDecision> FusionGraph::NextMerge(const PoseLookup& poses) {
  std::vector<std::pair<int, Key>> candidates;
  for (const auto& [key, w] : weight_)
    if (w > options_.merge_threshold && !merged_.count(key) && !Joined(key.first, key.second))
      candidates.push_back({w, key});
  // Heaviest first; ties by node ids for determinism.
  std::sort(candidates.begin(), candidates.end(), [](const auto& x, const auto& y) {
    return x.first != y.first ? x.first > y.first : x.second < y.second;
  });
  for (const auto& [w, key] : candidates) {
    MergeDecision d;
    d.node_a = key.first;
    d.node_b = key.second;
    d.weight = w;
    auto transform = EstimateMapTransform(overlaps_[key], poses, &d.inlier_points);
    if (!transform) continue;
    d.map_a_from_map_b = *transform;
    d.overlaps = overlaps_[key];
    d.receiver = node_size_[key.first] >= node_size_[key.second] ? key.first : key.second;
    MarkMerged(key.first, key.second);
    return d;
  }
  return std::nullopt;
}

}  // namespace dslam::mnode
