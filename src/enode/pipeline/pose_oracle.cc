#include "enode/pipeline/pose_oracle.h"

#include <algorithm>
#include <cmath>

namespace dslam::enode {

common::Result<OracleParts> ParseOracleParts(const std::string& name) {
  if (name == "rotation") return OracleParts::kRotation;
  if (name == "direction") return OracleParts::kDirection;
  if (name == "both") return OracleParts::kBoth;
  return common::Status::Error("oracle parts must be rotation, direction or both (not '" + name + "')");
}

PoseOracle::PoseOracle(common::Trajectory truth, OracleParts parts, double tolerance_s)
    : truth_(std::move(truth)), parts_(parts), tolerance_s_(tolerance_s) {
  std::stable_sort(truth_.begin(), truth_.end(), [](const auto& a, const auto& b) {
    return a.timestamp_s < b.timestamp_s;
  });
}

const common::Rigid3d* PoseOracle::Find(double t) const {
  const auto it = std::lower_bound(truth_.begin(), truth_.end(), t, [](const auto& p, double v) {
    return p.timestamp_s < v;
  });
  const common::StampedPose* best = nullptr;
  if (it != truth_.end()) best = &*it;
  if (it != truth_.begin() && (!best || t - std::prev(it)->timestamp_s < best->timestamp_s - t))
    best = &*std::prev(it);
  if (!best || std::abs(best->timestamp_s - t) > tolerance_s_) return nullptr;
  return &best->world_from_cam;
}

std::optional<common::Rigid3d> PoseOracle::FrameFromKeyframe(double frame_s,
                                                              double keyframe_s) const {
  const common::Rigid3d* world_from_frame = Find(frame_s);
  const common::Rigid3d* world_from_kf = Find(keyframe_s);
  if (!world_from_frame || !world_from_kf) return std::nullopt;
  return world_from_frame->Inverse() * *world_from_kf;
}

std::optional<Eigen::Quaterniond> PoseOracle::Rotation(double frame_s, double keyframe_s) const {
  const std::optional<common::Rigid3d> truth = FrameFromKeyframe(frame_s, keyframe_s);
  if (!truth) return std::nullopt;
  return truth->rotation;
}

common::Rigid3d PoseOracle::Apply(double frame_s, double keyframe_s,
                                  const common::Rigid3d& tracked) const {
  const std::optional<common::Rigid3d> found = FrameFromKeyframe(frame_s, keyframe_s);
  if (!found) return tracked;
  const common::Rigid3d& truth = *found;
  common::Rigid3d out = tracked;
  if (parts_ != OracleParts::kDirection) out.rotation = truth.rotation;
  if (parts_ != OracleParts::kRotation && truth.translation.norm() > 1e-12)
    out.translation = truth.translation.normalized() * tracked.translation.norm();
  return out;
}

}  // namespace dslam::enode
