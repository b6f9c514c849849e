// The node's own virtual objects (DESIGN.md, AR): each placed object gets its id (the owner
// node in the high 32 bits, then the placement count), its owner and the node's colour; it
// is removed or resized by id (the AR window) or by placement order (an AR script's index).
// Objects are never erased: a removed one stays, flagged, so peers learn of the removal.
// Peers' objects live in the joined map (enode/merge). Plain data: the collaboration thread
// owns it.
#pragma once

#include <cstdint>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::enode {

class ArObjectStore {
 public:
  explicit ArObjectStore(uint32_t node) : node_(node) {}

  // Gives `object` its id, owner and colour and keeps it.
  const common::VirtualObject& Add(common::VirtualObject object);
  // The changed object, or an error when `id` is not one of this node's objects in the
  // store (or was removed already), or the factor is not a positive finite number.
  common::Result<common::VirtualObject> Remove(uint64_t id);
  common::Result<common::VirtualObject> Resize(uint64_t id, double factor);
  // The index-th object placed (from 0); an error when there is none.
  common::Result<common::VirtualObject> RemoveAt(int index);

  const std::vector<common::VirtualObject>& objects() const { return objects_; }

 private:
  common::VirtualObject* Live(uint64_t id);

  uint32_t node_;
  std::vector<common::VirtualObject> objects_;  // in placement order; index = id's low bits
};

}  // namespace dslam::enode
