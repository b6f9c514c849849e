// What the collaboration thread tells map observers (the viewer, map snapshots) after every
// change of the map it knows: its own keyframes at their latest optimised poses and the
// merged peers' keyframes placed in its frame, with the pose-graph edges and the virtual
// objects. Keyframes are
// shared, immutable; an update is cheap to copy and safe to read on any thread.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "common/map/map_types.h"

namespace dslam::enode {

struct MapUpdate {
  enum class Reason {
    kOwnKeyframe,   // a keyframe of ours entered the pose graph
    kOptimised,     // our pose graph was optimised
    kMergeCommand,  // the mnode ordered a merge (the peer's map is not here yet)
    kPeerMap,       // a merged peer's whole map arrived and was joined
    kPeerData,      // a peer's keyframe / pose graph / object
    kObjects,       // the AR window placed, removed or resized one of our objects
    kFinal,         // the run is over
  };
  struct PlacedKeyframe {
    common::KeyframePtr keyframe;
    common::Sim3d map_from_kf;  // in this node's map frame
    uint32_t owner = 0;         // node that made it
  };
  Reason reason = Reason::kOwnKeyframe;
  uint32_t node = 0;
  int merges = 0;      // merge commands received so far
  int peer_maps = 0;   // peer maps received so far
  std::vector<PlacedKeyframe> keyframes;     // own first, then peers'
  std::vector<common::PoseGraphEdge> edges;  // own and (after a merge) the joined graph's
  // Every virtual object known, own and peers' (removed ones flagged), anchored to keyframes
  // that may not be in `keyframes` yet (a keyframe still being mapped, a peer's in transit).
  std::vector<common::VirtualObject> objects;
};

using MapListener = std::function<void(const MapUpdate&)>;

const char* MapUpdateReasonName(MapUpdate::Reason reason);

}  // namespace dslam::enode
