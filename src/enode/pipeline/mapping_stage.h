// The mapping thread: owns the current keyframe and its DepthMap. Starts the map from the
// two-view request, refines the depth with every tracked frame (epipolar stereo +
// fusion + regularisation), makes new keyframes by propagating the depth (mean inverse
// depth re-normalised to 1, the scale going into the Sim(3) edge), and hands finished
// keyframes with their pose-graph edge to constraint search. After a relocalisation it
// rebuilds the old keyframe's depth, checks the pose by direct alignment and starts a new
// keyframe there. After every request it publishes the keyframe snapshot tracking should use.
#pragma once

#include <memory>
#include <optional>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "enode/mapping/depth_map.h"
#include "enode/tracking/direct_tracker.h"
#include "enode/pipeline/messages.h"

namespace dslam::enode {

struct MappingStageOptions {
  DepthMapOptions depth;
  uint32_t node_id = 0;
  // Local id of the first keyframe made (after a loaded map: one past its last).
  uint32_t first_local_id = 0;
  // Index of the first sub-map started after a tracking loss (after a loaded map with
  // sub-maps: one past its last).
  uint32_t first_submap = 1;
  // Two-view seeds: relative standard deviation of the triangulated inverse depth.
  float seed_relative_sigma = 0.2f;
  // Points per pyramid level handed to tracking (0 = all).
  int tracking_max_points = 6000;
  // Two-view start: rounds of (direct alignment of the second view against the new depth,
  // depth search again with the refined pose); 0 = use the essential-matrix pose only.
  int init_refinements = 2;
  TrackerOptions init_tracker;
  // Information of the log-scale part of odometry edges.
  double edge_scale_information = 1e4;
  // Relocalisation is accepted when direct alignment against the old keyframe holds and
  // moves the relocaliser's camera centre by at most this (keyframe units: mean depth 1).
  double relocalisation_max_correction = 0.1;
};

class MappingStage {
 public:
  MappingStage(const common::PinholeCamera& camera, MappingStageOptions options,
               common::BoundedQueue<MappingRequest>* in, common::BoundedQueue<MappingUpdate>* updates,
               common::BoundedQueue<FinishedKeyframe>* out)
      : camera_(camera), options_(options), in_(in), updates_(updates), out_(out),
        next_local_id_(options.first_local_id), map_id_(options.node_id),
        next_submap_(options.first_submap) {}

  // Runs until the request queue is closed; finishes the last keyframe, closes `out`.
  void Run();

 private:
  struct ActiveKeyframe {
    common::KeyframeId id;
    FramePtr frame;
    common::Sim3d world_from_kf;
    std::unique_ptr<DepthMap> depth;
    std::optional<common::PoseGraphEdge> edge_from_previous;
  };

  void HandleInit(const InitRequest& req);
  void HandleTracked(const TrackedFrame& tf);
  void HandleRelocalise(const RelocaliseRequest& req);
  // A keyframe at `frame` from `depth` (keyframe `from` at world_from_from) propagated by
  // frame_from_kf, with its odometry edge from `from`.
  ActiveKeyframe StartKeyframe(const DepthMap& depth, common::KeyframeId from,
                               const common::Sim3d& world_from_from, const FramePtr& frame,
                               const common::Rigid3d& frame_from_kf,
                               const Eigen::Matrix<double, 6, 6>& information);
  void Publish(std::optional<common::Rigid3d> second_from_kf,
               std::optional<bool> relocalised = std::nullopt);
  void FinishCurrent();
  common::KeyframeId NextId() { return {map_id_, next_local_id_++}; }

  const common::PinholeCamera camera_;
  const MappingStageOptions options_;
  common::BoundedQueue<MappingRequest>* in_;
  common::BoundedQueue<MappingUpdate>* updates_;
  common::BoundedQueue<FinishedKeyframe>* out_;

  // Mapping-thread state.
  std::optional<ActiveKeyframe> current_;
  uint32_t next_local_id_;
  uint32_t map_id_;       // the map new keyframes belong to (the node's, or a sub-map's)
  uint32_t next_submap_;
};

}  // namespace dslam::enode
