// The enode's own keyframes with their feature database, shared between the
// constraint-search thread (which adds every finished keyframe and searches its
// constraints) and the tracking thread (which relocalises against it after a loss).
// One mutex guards everything; relocalisation only runs while tracking is lost, so the
// two rarely wait for each other.
#pragma once

#include <condition_variable>
#include <mutex>
#include <vector>

#include "enode/constraint_search/constraint_search.h"

namespace dslam::enode {

class MapIndex {
 public:
  // Aborts on invalid options (check them first with options.Check()).
  explicit MapIndex(const ConstraintSearchOptions& options) : search_(options) {}

  // Constraint-search thread: the constraints between `keyframe` and the keyframes indexed
  // so far but those in `skip` (when `search`), then adds it. A keyframe without features
  // is counted but not indexed. Poses are the mapping thread's (odometry-chained)
  // estimates, consistent with each other.
  common::Result<std::vector<FoundConstraint>> AddAndConstrain(
      common::KeyframePtr keyframe, bool search, const std::vector<common::KeyframeId>& skip = {});

  // Before the threads start: a keyframe of a loaded map (with its features), indexed
  // without a constraint search and not counted in processed(). Fails when it has no
  // features of the database's type.
  common::Status Restore(common::KeyframePtr keyframe);

  // Tracking thread: relocalises a frame against the indexed keyframes. On success,
  // `*keyframe` is the keyframe it was localised against.
  common::Result<Relocalisation> Relocalise(const cv::Mat& image, const common::PinholeCamera& camera,
                                            common::KeyframePtr* keyframe) const;

  // Keyframes handed to AddAndConstrain so far (indexed or not).
  int processed() const;
  // Waits until `n` keyframes were processed or `timeout_s` passed; true if they were.
  bool WaitForProcessed(int n, double timeout_s) const;

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable processed_cv_;
  ConstraintSearch search_;               // guarded by mutex_
  std::vector<common::KeyframePtr> map_;  // indexed keyframes, guarded by mutex_
  int processed_ = 0;                     // guarded by mutex_
};

}  // namespace dslam::enode
