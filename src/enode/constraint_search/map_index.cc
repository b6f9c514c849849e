#include "enode/constraint_search/map_index.h"

#include <chrono>

namespace dslam::enode {

using common::Result;

Result<std::vector<FoundConstraint>> MapIndex::AddAndConstrain(
    common::KeyframePtr keyframe, bool search, const std::vector<common::KeyframeId>& skip) {
  std::vector<FoundConstraint> found;
  common::Status status;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool usable = !keyframe->features.empty() &&
                        keyframe->descriptor_type == search_.options().database.type;
    if (usable && search && !map_.empty()) {
      Result<std::vector<FoundConstraint>> r = search_.FindConstraints(*keyframe, map_, skip);
      if (r.ok()) {
        found = std::move(*r);
      } else {
        status = r.status();
      }
    }
    if (usable) {
      const common::Status added = search_.AddKeyframe(*keyframe);
      if (added.ok()) {
        map_.push_back(std::move(keyframe));
      } else if (status.ok()) {
        status = added;
      }
    }
    ++processed_;
  }
  processed_cv_.notify_all();
  if (!status.ok()) return status;
  return found;
}

common::Status MapIndex::Restore(common::KeyframePtr keyframe) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (keyframe->features.empty() || keyframe->descriptor_type != search_.options().database.type)
    return common::Status::Error("keyframe " + keyframe->id.ToString() +
                                 " has no features of the database's descriptor type");
  DSLAM_RETURN_IF_ERROR(search_.AddKeyframe(*keyframe));
  map_.push_back(std::move(keyframe));
  return common::Status::Ok();
}

Result<Relocalisation> MapIndex::Relocalise(const cv::Mat& image, const common::PinholeCamera& camera,
                                            common::KeyframePtr* keyframe) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (map_.empty()) return common::Status::Error("relocaliser: no keyframes indexed yet");
  Result<Relocalisation> r = search_.Relocalise(image, camera, map_);
  if (r.ok() && keyframe) {
    for (const common::KeyframePtr& kf : map_)
      if (kf->id == r->keyframe) *keyframe = kf;
  }
  return r;
}

int MapIndex::processed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return processed_;
}

bool MapIndex::WaitForProcessed(int n, double timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return processed_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                [&] { return processed_ >= n; });
}

}  // namespace dslam::enode
