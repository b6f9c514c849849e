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
  // A merge just decided, its commands to both nodes, before the decision is announced or
  // either is sent: an mnode with a state dir persists it here, as one decision.
  virtual common::Status RecordMerge(uint32_t /*node_a*/, const common::MergeCommand& /*to_a*/,
                                     uint32_t /*node_b*/, const common::MergeCommand& /*to_b*/) {
    return common::Status::Ok();
  }
};

}  // namespace dslam::mnode
