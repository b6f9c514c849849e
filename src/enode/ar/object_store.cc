#include "enode/ar/object_store.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "enode/ar/ar_interaction.h"

namespace dslam::enode {

const common::VirtualObject& ArObjectStore::Add(common::VirtualObject object) {
  object.owner = node_;
  object.id = (static_cast<uint64_t>(node_) << 32) | objects_.size();
  object.rgba = node_ % 2 == 1 ? 0xff8020ffu : 0x2080ffffu;
  object.removed = false;
  objects_.push_back(object);
  return objects_.back();
}

common::VirtualObject* ArObjectStore::Live(uint64_t id) {
  auto it = std::find_if(objects_.begin(), objects_.end(),
                         [&](const common::VirtualObject& o) { return o.id == id; });
  return it == objects_.end() || it->removed ? nullptr : &*it;
}

common::Result<common::VirtualObject> ArObjectStore::Remove(uint64_t id) {
  common::VirtualObject* o = Live(id);
  if (!o) return common::Status::Error("AR: " + ObjectName(id) + " is not one of this node's cubes");
  o->removed = true;
  return *o;
}

common::Result<common::VirtualObject> ArObjectStore::Resize(uint64_t id, double factor) {
  common::VirtualObject* o = Live(id);
  if (!o) return common::Status::Error("AR: " + ObjectName(id) + " is not one of this node's cubes");
  if (!(factor > 0) || !std::isfinite(factor)) return common::Status::Error("AR: bad size factor");
  o->size *= factor;
  return *o;
}

common::Result<common::VirtualObject> ArObjectStore::RemoveAt(int index) {
  if (index < 0 || static_cast<size_t>(index) >= objects_.size())
    return common::Status::Error("AR: no object number " + std::to_string(index) + " placed yet");
  objects_[index].removed = true;
  return objects_[index];
}

}  // namespace dslam::enode
