// A growing database of keyframe descriptors for many keyframes (one per enode in the
// mnode; the keyframes of the local map in the enode's constraint search): SIFT (L2) in our
// own randomised kd-forest (kd_forest.h: descriptors as bytes, deterministic), ORB
// (Hamming) in FLANN's LSH index. Keyframes are added incrementally (rebuilding when the
// index has doubled). A query returns, per database keyframe, the matches that pass a
// per-keyframe ratio test.
//
// Threads: Add() needs exclusive access; concurrent Query() calls on a database that is not
// being modified are safe (searches are const). FLANN types stay in the .cc.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "common/features/descriptor_matching.h"
#include "common/map/map_types.h"

namespace dslam::common {

struct KeyframeDatabaseOptions {
  DescriptorType type = DescriptorType::kSift;
  // SIFT: randomised kd-forest (kd_forest.h): trees, points per leaf and the number of
  // distance computations per query descriptor (approximate; -1 = exact linear scan). The
  // first leaf of every tree is always checked, so small budgets cost about the same.
  int kdtree_trees = 4;
  int leaf_size = 12;
  int checks = 16;
  // ORB: LSH tables, key bits and multi-probe level.
  int lsh_tables = 8;
  int lsh_key_bits = 16;
  int lsh_probe_level = 1;
  // Nearest neighbours per query descriptor. The ratio test is per database keyframe: the
  // best neighbour in keyframe K against the second best in K (or the k-th neighbour
  // overall, a lower bound for it), so a place seen by several keyframes still matches.
  int knn = 6;
  double ratio = 0.8;
  // An index is rebuilt once it has grown by this factor since the last build.
  double rebuild_threshold = 2.0;

  Status Check() const;
};

struct KeyframeMatches {
  KeyframeId id;
  // query = row of the query descriptors, train = feature index in keyframe `id`.
  std::vector<FeatureMatch> matches;
};

class KeyframeDatabase {
 public:
  // Aborts on invalid options (check them first with options.Check()).
  explicit KeyframeDatabase(const KeyframeDatabaseOptions& options = {});
  ~KeyframeDatabase();
  KeyframeDatabase(KeyframeDatabase&&) noexcept;
  KeyframeDatabase& operator=(KeyframeDatabase&&) noexcept;
  KeyframeDatabase(const KeyframeDatabase&) = delete;
  KeyframeDatabase& operator=(const KeyframeDatabase&) = delete;

  // Adds a keyframe's descriptors (copied). Errors: wrong type/length, id already present.
  Status Add(KeyframeId id, const cv::Mat& descriptors);
  Status Add(const Keyframe& keyframe);

  // Per database keyframe with at least `min_matches` matches, most matches first.
  Result<std::vector<KeyframeMatches>> Query(const cv::Mat& descriptors, int min_matches = 1) const;
  // The same for a keyframe's descriptors; the keyframe itself is never reported.
  Result<std::vector<KeyframeMatches>> QueryKeyframe(const Keyframe& keyframe,
                                                     int min_matches = 1) const;

  bool Contains(KeyframeId id) const;
  size_t NumKeyframes() const;
  size_t NumDescriptors() const;
  const KeyframeDatabaseOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dslam::common
