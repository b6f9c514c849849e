// What the AR window asks the collaboration thread (CollabHub::OnArEdit) to do with the
// node's virtual objects. Placing is the scripted placement (object_placement.h) on the
// depth the window showed: the semi-dense points of the keyframe the clicked frame was
// tracked against, which may still be being mapped. The hub gives the object its id and
// owner, keeps it with the scripted ones and sends it to merged peers.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/geometry/sim3.h"
#include "common/map/map_types.h"

namespace dslam::enode {

// The surface under the window's cursor: a keyframe's semi-dense points and the view.
struct ArSurface {
  common::KeyframeId keyframe;  // the anchor of what is placed on it
  std::shared_ptr<const std::vector<Eigen::Vector3d>> points_in_kf;
  common::Sim3d cam_from_kf;  // the frame the user clicked on
  common::PinholeCamera camera;
};

struct ArEdit {
  enum class Kind { kPlace, kRemove, kResize } kind = Kind::kPlace;
  // kPlace: a cube on `surface` under `pixel` (size_rel as in ar_script.h).
  ArSurface surface;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  std::optional<double> size_rel;
  // kRemove / kResize: an own object, and the size factor.
  uint64_t object = 0;
  double factor = 1.0;
};

// The edit's outcome: the object as it now is, or why nothing changed.
struct ArEditResult {
  common::Status status;
  std::optional<common::VirtualObject> object;
};
// Called once per edit, on the collaboration thread (or at once if the hub is not running).
using ArEditReply = std::function<void(const ArEditResult&)>;

}  // namespace dslam::enode
