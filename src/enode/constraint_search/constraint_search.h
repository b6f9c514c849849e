// Constraint search of the enode (DESIGN.md, "constraint search" module): for a new keyframe
// with features, Sim(3) edges to its neighbours in the map (by pose distance) and to
// loop-closure candidates (by feature-database query), each verified by RANSAC in both
// directions; and relocalisation of a frame after tracking loss (relocalisation.h).
//
// A plain class without threads: the app's constraint-search thread owns one instance,
// feeds it keyframes and map snapshots, and forwards the edges to the optimisation thread.
#pragma once

#include <optional>
#include <vector>

#include "common/core/status.h"
#include "common/features/keyframe_database.h"
#include "common/features/keyframe_match.h"
#include "common/map/map_types.h"
#include "enode/constraint_search/direct_refinement.h"
#include "enode/constraint_search/relocalisation.h"

namespace dslam::enode {

struct ConstraintSearchOptions {
  common::KeyframeDatabaseOptions database;
  common::KeyframeMatchOptions match;
  // Neighbours: the closest keyframes whose camera centre lies within
  // max_neighbour_distance x (the new keyframe's median scene depth, in map units) and whose
  // optical axis is within max_neighbour_angle_deg.
  int max_neighbours = 4;
  double max_neighbour_distance = 1.0;
  double max_neighbour_angle_deg = 45.0;
  // Loop closures: database hits with at least min_database_matches ratio-test matches,
  // best first, that are not neighbours.
  int max_loop_candidates = 3;
  int min_database_matches = 15;
  // An accepted edge needs this many inliers (both directions together).
  int min_inliers = 20;
  // Edge information (edge_information.h).
  double min_relative_sigma = 0.003;
  double information_scale = 0.25;
  // Refine every verified edge by direct alignment (direct_refinement.h) and reject the
  // edges that do not hold up photometrically; its information replaces the rotation and
  // translation part of the feature-based one.
  bool direct_refinement = true;
  DirectRefinementOptions direct;
  // Cap on the information of a refined edge's log-scale: feature depths far from the
  // camera are noisier than the point model assumes, and scale is what odometry (1e4 per
  // edge) already carries well between nearby keyframes.
  double max_scale_information = 100.0;
  double direct_information_scale = 1.0;
  RelocaliserOptions relocaliser;

  common::Status Check() const;
};

enum class ConstraintKind { kNeighbour, kLoopClosure };

struct FoundConstraint {
  // from = the new keyframe, to = the other; from_from_to = new_kf_from_other_kf.
  common::PoseGraphEdge edge;
  ConstraintKind kind = ConstraintKind::kNeighbour;
  int inliers = 0;
  int matches = 0;
  double rms_relative_error = 0.0;
};

class ConstraintSearch {
 public:
  // Aborts on invalid options (check them first with options.Check()).
  explicit ConstraintSearch(const ConstraintSearchOptions& options = {});

  // Adds a keyframe's features to the loop-closure/relocalisation database.
  common::Status AddKeyframe(const common::Keyframe& keyframe);

  // Constraints between `keyframe` and the keyframes of the map snapshot `map` (their
  // map_from_kf are the current estimates), except those in `skip`. `keyframe` itself is
  // skipped if present; it is not added to the database (call AddKeyframe afterwards).
  common::Result<std::vector<FoundConstraint>> FindConstraints(
      const common::Keyframe& keyframe, const std::vector<common::KeyframePtr>& map,
      const std::vector<common::KeyframeId>& skip = {}) const;

  // Relocalises a frame against the database keyframes present in `map`.
  common::Result<Relocalisation> Relocalise(const cv::Mat& image,
                                            const common::PinholeCamera& camera,
                                            const std::vector<common::KeyframePtr>& map) const;

  const common::KeyframeDatabase& database() const { return database_; }
  const ConstraintSearchOptions& options() const { return options_; }

 private:
  // Verifies one candidate pair; nullopt when it does not hold up.
  std::optional<FoundConstraint> Verify(const common::Keyframe& keyframe,
                                        const common::Keyframe& other,
                                        ConstraintKind kind) const;

  ConstraintSearchOptions options_;
  common::KeyframeDatabase database_;
};

}  // namespace dslam::enode
