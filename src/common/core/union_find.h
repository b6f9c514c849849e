// Groups that only ever join (the fusion graph's merged maps, a node's joined sub-maps,
// the fleet score's correct merges): one union-find over ids, with path halving. An id
// never added is a group of its own.
#pragma once

#include <map>

namespace dslam::common {

template <typename Id>
class UnionFind {
 public:
  // The id a group is known by. Not const in effect: it shortens the paths it walks.
  Id Find(Id id) const {
    auto it = parent_.find(id);
    while (it != parent_.end() && it->second != id) {
      const auto up = parent_.find(it->second);
      if (up != parent_.end()) it->second = up->second;  // path halving
      id = it->second;
      it = parent_.find(id);
    }
    return id;
  }
  bool Same(Id a, Id b) const { return Find(a) == Find(b); }
  // Joins the groups of a and b; the group keeps b's root as its id. False when they were
  // one group already.
  bool Join(Id a, Id b) {
    const Id ra = Find(a), rb = Find(b);
    parent_.emplace(rb, rb);
    if (ra == rb) return false;
    parent_[ra] = rb;
    return true;
  }

 private:
  mutable std::map<Id, Id> parent_;
};

}  // namespace dslam::common
