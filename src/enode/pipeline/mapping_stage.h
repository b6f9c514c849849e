// The mapping thread: owns the current keyframe and its DepthMap. Starts the map from the
// two-view request, refines the depth with every tracked frame (epipolar stereo +
// fusion + regularisation), makes new keyframes by propagating the depth (mean inverse
// depth re-normalised to 1, the scale going into the Sim(3) edge), and hands finished
// keyframes with their pose-graph edge to constraint search. After a relocalisation it
// rebuilds the old keyframe's depth, checks the pose by direct alignment and starts a new
// keyframe there. After every request it publishes the keyframe snapshot tracking should use.
#pragma once

#include <algorithm>
#include <deque>
#include <memory>
#include <optional>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "enode/mapping/depth_map.h"
#include "enode/tracking/direct_tracker.h"
#include "enode/window/photometric_window.h"
#include "enode/pipeline/messages.h"
#include "enode/pipeline/pose_oracle.h"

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
  // Local window (docs/enode.md, "Local window"): when a keyframe is made, a photometric
  // bundle adjustment over the newest `window_keyframes` keyframes: handed-on keyframes held
  // fixed (anchors), then `window_pending` finished keyframes not yet handed on, the current
  // keyframe and the new frame, all free. A finished keyframe is handed on to constraint
  // search after `window_pending` more keyframes. window_keyframes 0 or 1: no window.
  int window_keyframes = 6;
  int window_pending = 1;
  // Handed-on keyframes the window keeps as anchors, and the keyframes a handed-on one is
  // related with through the window (its anchors and theirs: FinishedKeyframe::window_related).
  int WindowAnchors() const { return std::max(0, window_keyframes - 2 - window_pending); }
  int WindowRelated() const { return 2 * WindowAnchors(); }
  WindowOptions window;
  // A window solve is kept only when it lowers the cost and changes no keyframe's depth
  // scale (median refined / prior inverse depth) by more than this factor.
  double window_max_scale_change = 1.2;
  // The rest of a keyframe's depth follows the window's refined points by a field over the
  // image and the depth (window/depth_change.h); false: by their median change alone. Goes
  // with window.prior_variance_scale 100 (docs/enode.md, "Local window").
  bool window_depth_field = true;
  // Deterministic replay: every tracked frame is mapped, in order. Otherwise (live camera,
  // --realtime) mapping that falls behind takes the newest frame and skips the frames queued
  // before it, so that a keyframe request waits for no older frame.
  bool deterministic = true;
  // The depth is regularised and handed to tracking after every this many tracked frames;
  // in between the frames only refine the filter (1: every frame). Always after a keyframe's
  // first `refresh_young_frames` frames, when its depth changes fastest, and at a new
  // keyframe.
  int refresh_every = 2;
  int refresh_young_frames = 3;
  // Diagnostic (pose_oracle.h; null: off): the depth filter observes with parts of the true
  // pose.
  std::shared_ptr<const PoseOracle> oracle;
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
    double log_a = 0.0, b = 0.0;  // brightness in the window (a = exp(log_a))
    int frames_observed = 0;      // tracked frames its depth has been refined with
  };
  // A finished keyframe still in the local window (not handed on yet).
  struct WindowEntry {
    std::shared_ptr<common::Keyframe> keyframe;
    std::shared_ptr<const common::ImagePyramid> pyramid;
    std::optional<common::PoseGraphEdge> edge_from_previous;
    double log_a = 0.0, b = 0.0;
  };

  // Asynchronous mode: `req` is a tracked frame that makes no keyframe and a newer tracked
  // frame is already queued behind it (before any other request).
  bool Superseded(const MappingRequest& req, const std::deque<MappingRequest>& queued) const;
  void HandleInit(const InitRequest& req);
  void HandleTracked(const TrackedFrame& tf);
  void HandleRelocalise(const RelocaliseRequest& req);
  // A keyframe at `frame` from `depth` (keyframe `from` at world_from_from) propagated by
  // frame_from_kf, with its odometry edge from `from`.
  ActiveKeyframe StartKeyframe(const DepthMap& depth, common::KeyframeId from,
                               const common::Sim3d& world_from_from, const FramePtr& frame,
                               const common::Rigid3d& frame_from_kf,
                               const Eigen::Matrix<double, 6, 6>& information);
  // Answers tracking: with the current keyframe's snapshot unless `with_reference` is false
  // (deterministic mode still answers, to keep the count; otherwise nothing is sent).
  void Publish(std::optional<common::Rigid3d> second_from_kf,
               std::optional<bool> relocalised = std::nullopt, bool with_reference = true);
  // Finishes the current keyframe: into the window, or on to constraint search.
  void FinishCurrent();
  // The window's photometric bundle adjustment when a keyframe is made at `tf`'s frame:
  // refines the window's poses and depths (the current keyframe's included) and returns the
  // frame's refined pose (tracking's when the solve is not kept) and brightness, and, when
  // the current keyframe was the window's fixed anchor, the information of the frame's
  // pose relative to it.
  common::Rigid3d RefineWindow(const TrackedFrame& tf, double* log_a, double* b,
                               std::optional<Eigen::Matrix<double, 6, 6>>* information);
  // Hands the oldest pending keyframes on while more than `keep` are left (they stay in the
  // window as anchors). keep = 0 with `chain_ends`: the anchors go too.
  void EmitWindow(size_t keep, bool chain_ends = false);
  common::KeyframeId NextId() { return {map_id_, next_local_id_++}; }

  const common::PinholeCamera camera_;
  const MappingStageOptions options_;
  common::BoundedQueue<MappingRequest>* in_;
  common::BoundedQueue<MappingUpdate>* updates_;
  common::BoundedQueue<FinishedKeyframe>* out_;

  // Mapping-thread state.
  std::optional<ActiveKeyframe> current_;
  std::deque<WindowEntry> window_;  // pending keyframes, oldest first
  // The last frame tracked against the current keyframe that made no keyframe: the
  // closing window solve when the stream ends.
  std::optional<TrackedFrame> last_tracked_;
  int frames_since_refresh_ = 0;  // tracked frames observed since the last regularisation
  // Handed-on keyframes still in the window as fixed anchors (pose, brightness and points
  // at hand-off), oldest first; cleared where the chain breaks (sub-map, relocalisation).
  std::deque<std::pair<common::KeyframeId, WindowKeyframe>> anchors_;
  // The window's neighbourhood of the next keyframe handed on: the keyframes handed on
  // before it in the same chain that shared a window with it or with one of its anchors
  // (twice the anchors, newest last; FinishedKeyframe::window_related).
  std::deque<common::KeyframeId> window_related_;
  // The last keyframe handed on and its pose then: odometry edges from it are recomputed
  // from the window's poses.
  std::optional<std::pair<common::KeyframeId, common::Sim3d>> last_emitted_;
  int handed_on_ = 0;  // finished keyframes pushed to constraint search
  uint32_t next_local_id_;
  uint32_t map_id_;       // the map new keyframes belong to (the node's, or a sub-map's)
  uint32_t next_submap_;
};

}  // namespace dslam::enode
