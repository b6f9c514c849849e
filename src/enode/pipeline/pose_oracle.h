// A diagnostic for sequences with ground truth: the depth filter observes every tracked
// frame with parts of its true pose relative to the keyframe instead of tracking's, while
// tracking, its output and the rest of mapping stay as they are. What the filter then gains
// is what tracking's error costs it (docs/enode.md, "Unfinished": tracking's rotation error
// through a turn). With enode --oracle-tracking, tracking itself aligns every frame with the
// true rotation held (Rotation below): what a perfect rotation estimate would give the whole
// node. Not for use without ground truth.
#pragma once

#include <optional>
#include <string>

#include "common/core/status.h"
#include "common/geometry/rigid3.h"
#include "common/io/trajectory_io.h"

namespace dslam::enode {

enum class OracleParts {
  kRotation,   // the true rotation; tracking's translation
  kDirection,  // tracking's rotation and translation length, the true translation direction
  kBoth,       // the true rotation and translation direction, tracking's translation length
};

// "rotation", "direction" or "both".
common::Result<OracleParts> ParseOracleParts(const std::string& name);

class PoseOracle {
 public:
  // `truth`: camera-to-world poses (any order, any scale: only rotations and directions are
  // used). Frames are looked up by timestamp, within `tolerance_s`.
  PoseOracle(common::Trajectory truth, OracleParts parts, double tolerance_s = 1e-3);

  // `tracked` (frame_from_kf, in the keyframe's units) with the chosen parts replaced by the
  // true frame_from_kf between the frames stamped `frame_s` and `keyframe_s`; unchanged when
  // either has no true pose or the true motion has no translation.
  common::Rigid3d Apply(double frame_s, double keyframe_s, const common::Rigid3d& tracked) const;
  // The true rotation of frame_from_kf between the frames stamped `frame_s` and
  // `keyframe_s`; none when either has no true pose.
  std::optional<Eigen::Quaterniond> Rotation(double frame_s, double keyframe_s) const;

  size_t size() const { return truth_.size(); }

 private:
  const common::Rigid3d* Find(double t) const;
  // The true frame_from_kf between the two stamps; none when either has no true pose.
  std::optional<common::Rigid3d> FrameFromKeyframe(double frame_s, double keyframe_s) const;

  common::Trajectory truth_;  // sorted by time
  OracleParts parts_;
  double tolerance_s_;
};

}  // namespace dslam::enode
