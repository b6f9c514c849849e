// Map-overlap and loop-closure detection (DESIGN.md, mnode): one keyframe database per
// enode; each incoming keyframe is matched against every database by M worker threads.
// A node's database takes the descriptor type (SIFT or ORB) of its first keyframe with
// features; keyframes are matched against the databases of their own type only.
// More than `min_matches` ratio-test matches with a database keyframe, confirmed by RANSAC
// Sim(3) over the matched features' 3D points with more than `min_inliers` inliers, is an
// overlap: a loop closure when both keyframes belong to one node, a fusion-graph edge when
// they belong to two.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "common/concurrency/worker_pool.h"
#include "common/core/status.h"
#include "common/features/keyframe_database.h"
#include "common/features/keyframe_match.h"
#include "common/map/map_types.h"

namespace dslam::mnode {

// The mnode's databases: the ratio test at 0.9 (the enode's constraint search keeps 0.8).
// On the overlap recall benchmark (dslam-experiment recall, docs/backend.md) 0.9 raised
// recall at 30-60 deg viewpoint difference from 50 % to about 60 % with 0 false positives
// on 2000 disjoint pairs; RANSAC over the 3D points keeps the looser matches honest.
inline common::KeyframeDatabaseOptions OverlapDatabaseOptions() {
  common::KeyframeDatabaseOptions o;
  o.ratio = 0.9;
  return o;
}

struct OverlapDetectorOptions {
  int threads = 1;         // M worker threads (0 = match on the caller's thread)
  int min_matches = 10;    // "more than 10 good matches"
  int min_inliers = 10;
  int candidates_per_database = 3;  // best-matching keyframes verified by RANSAC per database
  int loop_min_gap = 20;   // same node: keyframes closer than this in local id are neighbours
  common::KeyframeMatchOptions match;
  // Every node's database; `type` is replaced by the type of the node's keyframes.
  common::KeyframeDatabaseOptions database = OverlapDatabaseOptions();
  // ORB nodes: ratio test and inliers instead of database.ratio and min_inliers. Hamming
  // distances tell matches apart less well than SIFT's: with the SIFT settings ORB keyframes
  // gave 13 false overlaps in 1000 disjoint pairs of the recall benchmark, with these none
  // in 2000 (docs/descriptors.md).
  double orb_ratio = 0.8;
  int orb_min_inliers = 12;
  common::Status Check() const;
};

struct DetectedOverlap {
  common::KeyframeId query;  // the incoming keyframe
  common::KeyframeId match;  // the database keyframe
  common::Sim3d query_from_match;
  int matches = 0;
  int inliers = 0;
  std::vector<Eigen::Vector3d> points_in_query, points_in_match;  // inlier pairs
  // Depth standard deviation of each inlier point (FeatureDepthSigma; 0 = unknown).
  std::vector<double> depth_sigma_query, depth_sigma_match;
  // One pixel in each keyframe's tangent plane (1 / focal length): how well a feature's
  // bearing is known.
  double bearing_sigma_query = 0, bearing_sigma_match = 0;
  // Both keyframes of one node (its first map or sub-maps): a loop closure, not a merge.
  bool same_node() const { return common::MapOwner(query.node) == common::MapOwner(match.node); }
};

class OverlapDetector {
 public:
  explicit OverlapDetector(OverlapDetectorOptions options);

  // Matches `keyframe` against all databases, then adds it to its node's database.
  // A keyframe without features is stored but finds nothing.
  common::Result<std::vector<DetectedOverlap>> Process(const common::KeyframePtr& keyframe);

  // Adds without matching (e.g. reloading persisted state).
  common::Status Insert(const common::KeyframePtr& keyframe);

  common::KeyframePtr Find(common::KeyframeId id) const;
  size_t NumKeyframes(uint32_t node) const;
  std::vector<uint32_t> Nodes() const;

 private:
  struct NodeDatabase {
    // Made at the node's first keyframe with descriptors, of that keyframe's type; later
    // keyframes of another type are kept in `keyframes` but not indexed.
    std::optional<common::KeyframeDatabase> database;
    std::map<common::KeyframeId, common::KeyframePtr> keyframes;
    bool type_mismatch_logged = false;
  };
  std::vector<DetectedOverlap> MatchAgainst(const common::Keyframe& query,
                                            const NodeDatabase& db) const;
  NodeDatabase& DatabaseFor(uint32_t node);

  OverlapDetectorOptions options_;
  common::WorkerPool pool_;
  // Written only by Process/Insert (one caller thread); workers read during a batch.
  std::map<uint32_t, std::unique_ptr<NodeDatabase>> databases_;
  mutable std::mutex mutex_;  // guards databases_ structure for Find/NumKeyframes readers
};

}  // namespace dslam::mnode
