// The fusion graph (DESIGN.md): vertices are enodes (or sub-maps), the weight c_ij of an
// edge is the number of features matched between keyframes of e_i and e_j, summed over
// keyframe pairs. When the heaviest edge between two maps not yet joined passes the merge
// threshold, a merge is decided: the relative Sim(3) between the two maps comes from all
// inlier 3D point pairs collected on that edge, placed with the latest keyframe poses.
// Never decides the same pair twice; nodes already joined (directly or through a chain)
// are never merged again.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/core/union_find.h"
#include "common/geometry/sim3.h"
#include "common/map/keyframe_id.h"

namespace dslam::mnode {

// One verified overlap between a keyframe of node a and one of node b.
struct KeyframeOverlap {
  common::KeyframeId a;
  common::KeyframeId b;
  common::Sim3d a_from_b;  // RANSAC estimate between the two keyframes
  int inliers = 0;
  int matches = 0;  // matched features (the edge weight contribution)
  std::vector<Eigen::Vector3d> points_in_a;  // inlier 3D points, keyframe a coordinates
  std::vector<Eigen::Vector3d> points_in_b;  // the same points, keyframe b coordinates
  // Depth standard deviation of each point in its keyframe (0 = unknown). The map
  // transform weighs every pair by it: early keyframes' depth is less certain.
  std::vector<double> sigma_a, sigma_b;
  // Bearing standard deviation of the points in each keyframe, tangent-plane units (0: the
  // ray refinement's default, a pixel at 640x480).
  double bearing_a = 0, bearing_b = 0;
  // The fusion-graph vertices the overlap counts for (0: the keyframes' map ids).
  uint32_t vertex_a = 0, vertex_b = 0;
};

struct MergeDecision {
  uint32_t node_a = 0;
  uint32_t node_b = 0;
  int weight = 0;                      // c_ab when decided
  common::Sim3d map_a_from_map_b;
  std::vector<KeyframeOverlap> overlaps;  // the keyframe correspondences behind it
  uint32_t receiver = 0;  // the heavier node, which receives the lighter node's map
  int inlier_points = 0;
};

struct FusionGraphOptions {
  int merge_threshold = 120;  // m: merge when c_ij > m
  double refit_median_factor = 2.5;  // robust refit: keep points within this x median error
  // Depth sigmas below this fraction of the median count as this fraction (weights floor).
  double min_sigma_fraction = 0.25;
  // A node's first keyframes (local id below this) carry the least refined depth: their
  // depth filter started from the two-view initialisation, and their features' depths are
  // biased by a few percent (S01 pairs: merge error 1.0 cm with them, 0.5 cm without). An
  // edge is decided on its mature weight (overlaps between later keyframes) and its
  // transform fitted on those; only when the whole weight exceeds young_fallback_factor (3) x m
  // are the young overlaps used too (6 merges the main job 2.26 s after the first overlap
  // instead of 0.80 s: docs/merge.md). 0: every keyframe counts alike.
  int young_keyframes = 3;
  double young_fallback_factor = 3.0;
  // After a merge, verified pairs between the merged maps go to both nodes as edges of their
  // joined graphs (CommandPlanner). false: a merge is decided once and left as it is.
  bool edges_after_merge = true;
  // The map transform, once fitted on the pooled 3D points, is refined with each point's
  // uncertainty along and across its keyframe's ray (common::RefineSim3OnRays): depth, the
  // least certain part of a point, no longer tilts the fit. false: the 3D fit alone.
  bool ray_refit = true;
  common::Status Check() const;
};

class FusionGraph {
 public:
  // Returns map_from_kf for a keyframe known to the mnode (latest pose graph), or nullopt.
  using PoseLookup = std::function<std::optional<common::Sim3d>(common::KeyframeId)>;
  // An edge between two vertices, (min, max).
  using Key = std::pair<uint32_t, uint32_t>;
  static Key MakeKey(uint32_t a, uint32_t b) { return {std::min(a, b), std::max(a, b)}; }

  explicit FusionGraph(FusionGraphOptions options = {});

  void AddNode(uint32_t node);
  // Number of keyframes a node has sent: the map's weight when choosing the receiver.
  void SetNodeSize(uint32_t node, int keyframes);
  // Adds an overlap between different nodes (a.node != b.node).
  void AddOverlap(KeyframeOverlap overlap);

  const FusionGraphOptions& options() const { return options_; }
  size_t NumOverlaps(uint32_t a, uint32_t b) const {
    const auto it = overlaps_.find(MakeKey(a, b));
    return it == overlaps_.end() ? 0 : it->second.size();
  }
  int Weight(uint32_t a, uint32_t b) const;        // c_ij: all matched features
  int MatureWeight(uint32_t a, uint32_t b) const;  // without overlaps of young keyframes
  bool Joined(uint32_t a, uint32_t b) const;  // same merged group
  std::vector<std::pair<uint32_t, uint32_t>> Edges() const;

  // The next merge to order, heaviest eligible edge first; marks the pair merged.
  // nullopt when no edge passes the threshold (or the Sim(3) cannot be computed yet).
  std::optional<MergeDecision> NextMerge(const PoseLookup& poses);

  // map_a_from_map_b fitted as a merge decision fits it (pooled inlier points, weighted,
  // robust refits), on every overlap between a and b so far (without young keyframes when
  // the mature ones give a fit) and the latest poses; nullopt without enough points.
  std::optional<common::Sim3d> MapTransform(uint32_t a, uint32_t b, const PoseLookup& poses) const;

  // An overlap of a node's first keyframes (FusionGraphOptions::young_keyframes).
  bool IsYoung(const KeyframeOverlap& o) const;

  // Marks a pair as already merged (e.g. state reloaded after a restart).
  void MarkMerged(uint32_t a, uint32_t b);

 private:
  std::optional<common::Sim3d> EstimateMapTransform(const std::vector<KeyframeOverlap>& overlaps,
                                                    const PoseLookup& poses,
                                                    int* inlier_points) const;

  FusionGraphOptions options_;

  std::map<Key, int> weight_, mature_weight_;
  std::map<Key, std::vector<KeyframeOverlap>> overlaps_;
  std::map<uint32_t, int> node_size_;
  common::UnionFind<uint32_t> groups_;  // merged groups
  std::set<Key> merged_;
};

}  // namespace dslam::mnode
