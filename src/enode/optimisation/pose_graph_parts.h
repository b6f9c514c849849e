// The parts of a node's pose graph that share one frame. The node's first keyframe starts
// the first part; after a tracking loss it could not recover from, the node starts a
// sub-map (common::SubmapId) whose first keyframe starts another part, with its own frame
// and gauge. An edge between two parts (a loop closure found by constraint search or
// ordered by the mnode) joins them: the newer part is moved into the older part's frame by
// the Sim(3) that edge implies, and the keyframes mapping adds to it later (whose poses
// mapping still chains in the old frame) get the same correction. Pure data; the
// optimisation thread owns it.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "common/map/map_types.h"

namespace dslam::enode {

class PoseGraphParts {
 public:
  // Parts of a graph loaded from a map file: its connected components, in vertex order.
  void Seed(const common::PoseGraph& graph);

  // A new vertex. With `predecessor` (its odometry edge's other end) it joins that part and
  // takes its correction; without, it starts a part. Returns the pose to insert.
  common::Sim3d AddVertex(common::KeyframeId id, const common::Sim3d& pose,
                          const std::optional<common::KeyframeId>& predecessor);

  // Call before adding `edge` to `graph`: when it links two parts, moves the newer part's
  // vertices in `graph` into the older part's frame, merges the parts and returns the map
  // id of the part that moved.
  std::optional<uint32_t> Join(const common::PoseGraphEdge& edge, common::PoseGraph* graph);

  // The gauge: the first vertex of each part.
  std::vector<common::KeyframeId> Anchors() const;
  int NumParts() const { return static_cast<int>(parts_.size()); }
  // Vertices outside the first part, with the map id naming their part.
  std::map<common::KeyframeId, uint32_t> Detached() const;
  // The map id naming a vertex's part (that of the part's first keyframe).
  std::optional<uint32_t> PartMap(common::KeyframeId id) const;

 private:
  struct Part {
    common::KeyframeId anchor;
    std::vector<common::KeyframeId> members;
  };
  int NewPart(common::KeyframeId anchor);

  std::map<int, Part> parts_;  // by creation order: the first is the node's first map
  std::map<common::KeyframeId, int> part_of_;
  std::map<common::KeyframeId, common::Sim3d> correction_;  // new_frame_from_mapping_frame
  int next_part_ = 0;
};

}  // namespace dslam::enode
