// Where the input module hands every received keyframe and pose graph. Overlap detection
// (src/mnode/overlap_detection/) and the fusion graph plug in here, wired by the App.
// Called from the input module's thread, in arrival order per node; implementations must
// not block for long (push to their own queue).
#pragma once

#include <cstdint>
#include <memory>

#include "common/map/map_types.h"

namespace dslam::mnode {

class KeyframeSink {
 public:
  virtual ~KeyframeSink() = default;
  virtual void OnKeyframe(const common::KeyframePtr& keyframe) = 0;
  virtual void OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) = 0;
  virtual void OnNodeConnected(uint32_t node) {}
  virtual void OnNodeDisconnected(uint32_t node) {}
};

}  // namespace dslam::mnode
