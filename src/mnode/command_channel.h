// How mnode modules (loop closure / merge decisions) send commands to an enode. Commands go
// on the control priority, ahead of any bulk data, and are never dropped silently: an error
// comes back when the node is not connected.
#pragma once

#include <cstdint>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::mnode {

class CommandChannel {
 public:
  virtual ~CommandChannel() = default;
  virtual common::Status SendLoopClosure(uint32_t node, const common::LoopClosureCommand& c) = 0;
  virtual common::Status SendMerge(uint32_t node, const common::MergeCommand& c) = 0;
};

}  // namespace dslam::mnode
