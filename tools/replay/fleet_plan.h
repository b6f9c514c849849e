// Who replays what (dslam-replay): agent i plays recorded stream i mod K as node
// first_node + i, starting at its own point of the stream (copies of one stream start
// evenly spread over it and wrap around, so they are at different places at any time and
// meet only where the path revisits), under its own random start transform
// replayed_map_from_recorded_map (a Sim(3): uniform rotation, translation within
// +-max_translation_m, log-uniform scale). Fixed seed = same plan.
#pragma once

#include <cstdint>
#include <vector>

#include "common/geometry/sim3.h"
#include "common/map/map_types.h"
#include "replay/fleet_streams.h"

namespace dslam::tools {

struct FleetPlanOptions {
  int agents = 2;
  uint32_t first_node = 101;
  uint64_t seed = 1;
  double max_translation_m = 5.0;
  double min_scale = 0.5, max_scale = 2.0;
  int max_keyframes = 0;  // per agent; 0 = the whole stream once
};

struct AgentPlan {
  uint32_t node = 0;                // replayed node id
  size_t stream = 0;                // index into the streams
  size_t start = 0;                 // first keyframe (index into the stream), then wrapping around
  size_t keyframes = 0;             // how many it sends
  common::Sim3d map_from_recorded;  // the applied start transform
};

common::Result<std::vector<AgentPlan>> PlanFleet(const FleetPlanOptions& options,
                                                 const std::vector<RecordedStream>& streams);

// The stream keyframe an agent sends as its k-th (0-based).
const common::KeyframePtr& AgentKeyframe(const AgentPlan& agent,
                                         const std::vector<RecordedStream>& streams, size_t k);

// `recorded` as the agent sends it as its keyframe number `local`: re-identified (the
// node part of the map id; sub-map index kept), posed at `recorded_pose` (map_from_kf of
// the recording) moved by the start transform. The transform's scale changes the map's
// units, so the keyframe's depth (inverse depth, variance, feature points) is rescaled with
// it and its pose keeps the recorded keyframe scale: as another enode with another
// initial scale would have built it.
common::Keyframe ReplayedKeyframe(const common::Keyframe& recorded,
                                  const common::Sim3d& recorded_pose, const AgentPlan& agent,
                                  uint32_t local);
// The agent's pose graph after it sent keyframes 0..count-1 (vertices and the recorded
// edges between them, re-identified and transformed).
common::PoseGraph ReplayedPoseGraph(const AgentPlan& agent,
                                    const std::vector<RecordedStream>& streams, size_t count,
                                    uint64_t revision);
// Re-identification of a recorded keyframe id for an agent (nullopt: not among the first
// `count` keyframes the agent sent).
std::optional<common::KeyframeId> ReplayedId(const AgentPlan& agent,
                                             const std::vector<RecordedStream>& streams,
                                             common::KeyframeId recorded, size_t count);

}  // namespace dslam::tools
