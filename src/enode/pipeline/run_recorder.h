// Thread-safe sink for what a run produces: tracked frame poses (written by tracking),
// finished keyframes and their optimised poses (written by optimisation), timings.
// Read once at the end by the output writer; the live windows poll the latest tracked view.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "common/geometry/rigid3.h"
#include "common/geometry/sim3.h"
#include "common/map/map_types.h"
#include "enode/pipeline/messages.h"

namespace dslam::enode {

struct FrameRecord {
  int index = 0;
  double timestamp_s = 0.0;
  common::KeyframeId kf;
  common::Rigid3d frame_from_kf;  // in the keyframe's units
};

// The latest tracked frame as tracking saw it: the image, the keyframe snapshot it was
// aligned to (possibly a keyframe still being mapped) and the frame's pose relative to it.
struct TrackedView {
  FramePtr frame;
  TrackingReferencePtr reference;
  common::Rigid3d frame_from_kf;
};

struct RunSnapshot {
  std::vector<FrameRecord> frames;
  std::vector<std::shared_ptr<const common::Keyframe>> keyframes;
  std::map<common::KeyframeId, common::Sim3d> world_from_kf;
  std::vector<double> tracking_ms;
  int frames_in = 0;
  int tracking_lost = 0;
  int relocalisations = 0;
  // Deterministic replay: relocalisations tried before constraint search had indexed every
  // keyframe handed on to it (it was still busy after TrackingOptions::relocalise_wait_s).
  int relocalise_waits_timed_out = 0;
  // Frames whose guesses fell short (the motion model's; for a frame replayed after the
  // two-view start, its interpolated pose and then constant velocity), so that the tracker
  // searched its hypotheses (alternative motions, rotations around the guess).
  int hypothesis_frames = 0;
  int submaps = 0;        // sub-maps started after tracking losses
  int submap_joins = 0;   // parts of the pose graph joined by a constraint
  // Keyframes whose pose is not in the node's first map's frame: the map id of the part of
  // the pose graph they are in (a sub-map not joined to the rest yet).
  std::map<common::KeyframeId, uint32_t> detached;
  bool initialised = false;  // a map was built (two-view start or the loaded map continued)
  std::string init_message;
  // A sub-map started after a tracking loss that never initialised before the end: the
  // run still built a map (initialised stays true); this says why the last part did not.
  std::string submap_not_initialised;
  // The learnt vignetting: log brightness at the farthest corner (v1 + v2; 0: none) and
  // whether tracking divides it out.
  double vignette_corner_log = 0.0;
  bool vignette_applied = false;
};

// The running totals of a RunSnapshot, cheap to read while the run goes on (status line).
struct RunCounts {
  int frames_in = 0;
  int frames = 0;  // tracked
  int keyframes = 0;
  int tracking_lost = 0;
};

class RunRecorder {
 public:
  void AddFrameIn() { std::lock_guard<std::mutex> l(mutex_); ++data_.frames_in; }
  void AddFrame(const FrameRecord& r) { std::lock_guard<std::mutex> l(mutex_); data_.frames.push_back(r); }
  void AddTrackingTime(double ms) { std::lock_guard<std::mutex> l(mutex_); data_.tracking_ms.push_back(ms); }
  void AddLost() { std::lock_guard<std::mutex> l(mutex_); ++data_.tracking_lost; }
  void AddRelocalisation() { std::lock_guard<std::mutex> l(mutex_); ++data_.relocalisations; }
  void AddRelocaliseWaitTimeout() { std::lock_guard<std::mutex> l(mutex_); ++data_.relocalise_waits_timed_out; }
  void AddHypothesisFrame() { std::lock_guard<std::mutex> l(mutex_); ++data_.hypothesis_frames; }
  void AddSubmap() { std::lock_guard<std::mutex> l(mutex_); ++data_.submaps; }
  void AddSubmapJoin() { std::lock_guard<std::mutex> l(mutex_); ++data_.submap_joins; }
  void SetDetached(std::map<common::KeyframeId, uint32_t> detached) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.detached = std::move(detached);
  }
  void SetInitialised(bool ok, const std::string& message) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.initialised = ok;
    data_.init_message = message;
  }
  void SetVignette(double corner_log, bool applied) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.vignette_corner_log = corner_log;
    data_.vignette_applied = applied;
  }
  void SetSubmapNotInitialised(const std::string& message) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.submap_not_initialised = message;
  }
  void AddKeyframe(std::shared_ptr<const common::Keyframe> kf) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.world_from_kf[kf->id] = kf->map_from_kf;
    data_.keyframes.push_back(std::move(kf));
  }
  void SetKeyframePose(common::KeyframeId id, const common::Sim3d& pose) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.world_from_kf[id] = pose;
  }
  RunSnapshot Snapshot() const { std::lock_guard<std::mutex> l(mutex_); return data_; }
  RunCounts Counts() const {
    std::lock_guard<std::mutex> l(mutex_);
    return {data_.frames_in, static_cast<int>(data_.frames.size()), static_cast<int>(data_.keyframes.size()),
            data_.tracking_lost};
  }
  // The latest tracked frame (tracking thread writes; the viewer and the AR window poll).
  // Cheap: shared pointers only.
  void SetCurrentView(TrackedView view) {
    std::lock_guard<std::mutex> l(mutex_);
    current_view_ = std::move(view);
  }
  std::optional<TrackedView> CurrentView() const {
    std::lock_guard<std::mutex> l(mutex_);
    return current_view_;
  }
  // The latest tracked camera in the map: its keyframe's pose (when it was made) times the
  // frame's pose relative to it.
  std::optional<common::Sim3d> CurrentCamera() const {
    std::lock_guard<std::mutex> l(mutex_);
    if (!current_view_ || !current_view_->reference) return std::nullopt;
    return current_view_->reference->world_from_kf *
           common::Sim3d(current_view_->frame_from_kf.Inverse());
  }

 private:
  mutable std::mutex mutex_;
  RunSnapshot data_;  // guarded by mutex_
  std::optional<TrackedView> current_view_;  // guarded by mutex_
};

}  // namespace dslam::enode
