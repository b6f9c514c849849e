// Thread-safe sink for what a run produces: tracked frame poses (written by tracking),
// finished keyframes and their optimised poses (written by optimisation), timings.
// Read once at the end by the output writer.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "common/geometry/rigid3.h"
#include "common/geometry/sim3.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct FrameRecord {
  int index = 0;
  double timestamp_s = 0.0;
  common::KeyframeId kf;
  common::Rigid3d frame_from_kf;  // in the keyframe's units
};

struct RunSnapshot {
  std::vector<FrameRecord> frames;
  std::vector<std::shared_ptr<const common::Keyframe>> keyframes;
  std::map<common::KeyframeId, common::Sim3d> world_from_kf;
  std::vector<double> tracking_ms;
  int frames_in = 0;
  int tracking_lost = 0;
  int relocalisations = 0;
  bool initialised = false;
  std::string init_message;
};

class RunRecorder {
 public:
  void AddFrameIn() { std::lock_guard<std::mutex> l(mutex_); ++data_.frames_in; }
  void AddFrame(const FrameRecord& r) { std::lock_guard<std::mutex> l(mutex_); data_.frames.push_back(r); }
  void AddTrackingTime(double ms) { std::lock_guard<std::mutex> l(mutex_); data_.tracking_ms.push_back(ms); }
  void AddLost() { std::lock_guard<std::mutex> l(mutex_); ++data_.tracking_lost; }
  void AddRelocalisation() { std::lock_guard<std::mutex> l(mutex_); ++data_.relocalisations; }
  void SetInitialised(bool ok, const std::string& message) {
    std::lock_guard<std::mutex> l(mutex_);
    data_.initialised = ok;
    data_.init_message = message;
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
  // The latest tracked camera (tracking thread writes, the viewer polls).
  void SetCurrentCamera(const common::Sim3d& world_from_cam) {
    std::lock_guard<std::mutex> l(mutex_);
    current_camera_ = world_from_cam;
  }
  std::optional<common::Sim3d> CurrentCamera() const {
    std::lock_guard<std::mutex> l(mutex_);
    return current_camera_;
  }

 private:
  mutable std::mutex mutex_;
  RunSnapshot data_;  // guarded by mutex_
  std::optional<common::Sim3d> current_camera_;  // guarded by mutex_
};

}  // namespace dslam::enode
