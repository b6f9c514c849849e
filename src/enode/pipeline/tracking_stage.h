// The tracking thread: initialises the map from two views, then aligns every frame to the
// current keyframe (DirectTracker) with a constant-velocity prior, decides new keyframes
// and detects loss. Input: frames; output: requests to mapping; feedback: keyframe
// snapshots from mapping. After a loss it relocalises against the keyframes indexed by
// constraint search (MapIndex) and asks mapping to continue from the keyframe found. In
// deterministic mode it waits for mapping's answer to every frame, at most mapping_lag
// frames behind (a keyframe's answer at once), so the same input gives the same output.
#pragma once

#include <deque>
#include <string>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "enode/constraint_search/map_index.h"
#include "enode/pipeline/messages.h"
#include "enode/pipeline/pose_oracle.h"
#include "enode/pipeline/run_recorder.h"
#include "enode/tracking/direct_tracker.h"
#include "enode/tracking/two_view_initializer.h"

namespace dslam::enode {

struct TrackingStageOptions {
  TrackerOptions tracker;
  InitializerOptions initializer;
  bool deterministic = true;
  // Deterministic mode: frame k is tracked against the keyframe depth as mapping left it
  // after frame k - 1 - mapping_lag, so that tracking one frame and mapping the one before
  // run at the same time (0: tracking waits for mapping after every frame). A keyframe
  // request is always answered before the next frame. 1 gains 1-2 ms a frame on 2 cores but
  // moved the KITTI two-agent experiment's merge beyond 1 deg (docs/enode.md).
  int mapping_lag = 0;
  // New keyframe when |t| * mean inverse depth exceeds this, or when the fraction of
  // keyframe points still inside the frame falls below min_inside_fraction.
  double keyframe_distance = 0.15;
  // ... or when this long has passed since the last new keyframe and the camera has moved
  // a quarter of keyframe_distance (slow or turning cameras still get keyframes spread over
  // time: what the mnode matches).
  double keyframe_max_interval_s = 1.0;
  float keyframe_rotation_deg = 15.f;
  float min_inside_fraction = 0.5f;
  // Asynchronous mode (live camera, --realtime): while a keyframe is being made and the last
  // frame saw fewer than this fraction of the keyframe's points inside, tracking waits (at
  // most keyframe_wait_s) for the new keyframe before the next frame rather than follow the
  // camera out of the old keyframe's view and lose it (a live camera's frames are dropped
  // meanwhile). 0: never wait.
  float wait_inside_fraction = 0.3f;
  // ... and when a keyframe has been pending for this many tracked frames (0: no limit).
  int max_pending_frames = 3;
  double keyframe_wait_s = 1.0;
  int progress_every = 50;  // frames between progress lines
  // Relocalisation (needs a MapIndex): tried from the relocalise_after_lost-th consecutive
  // lost frame on, then on every relocalise_every-th one.
  int relocalise_after_lost = 2;
  int relocalise_every = 1;
  // A tracked frame whose inlier fraction fell below this ratio of the previous frame's is
  // suspect: relocalisation is tried, and it never becomes a keyframe.
  float suspect_ratio = 0.7f;
  // After this many suspect frames in a row, the lower inlier fraction becomes the new normal.
  int max_suspect_frames = 15;
  // Deterministic mode: how long to wait for constraint search to index the finished
  // keyframes before relocalising (so the result does not depend on thread timing).
  double relocalise_wait_s = 10.0;
  // A map was loaded (--load-map) into the MapIndex: before two-view initialisation, the
  // first this many frames are relocalised against it; the first that succeeds continues
  // the loaded map. 0: start a new map by two-view initialisation directly.
  int start_relocalise_frames = 0;
  // Tracking lost for this long (frame timestamps) without a relocalisation: the node
  // starts a new sub-map by two-view initialisation (common::SubmapId; mapping names its
  // keyframes), which joins the rest when a constraint links it. 0: never, stay lost.
  double new_submap_after_lost_s = 2.0;
  // A frame with fewer than this fraction of pixels (pyramid level 1) whose gradient
  // reaches textured_gradient grey levels per pixel is lost without being tracked.
  float min_textured_fraction = 0.01f;
  // The constant-velocity guess is scaled to the time since the last tracked frame (lost
  // or dropped frames in between), up to this many frame intervals.
  double max_extrapolation_steps = 8.0;
  float textured_gradient = 6.f;
  // The camera's vignetting, learnt from the tracked frames (tracking/vignette_estimator.h).
  // Off unless asked for (enode --vignette): forward driving fools the fit (docs/enode.md,
  // "Vignetting").
  VignetteEstimatorOptions vignette = [] {
    VignetteEstimatorOptions v;
    v.enabled = false;
    return v;
  }();
  // Diagnostic (pose_oracle.h, enode --oracle-tracking; null: off): every frame is aligned
  // with its true rotation relative to the keyframe held, translation and brightness
  // estimated; the depth filter then observes that pose.
  std::shared_ptr<const PoseOracle> rotation_oracle;
};

// Fraction of pyramid level 1's pixels with |gradient| >= min_gradient.
float TexturedFraction(const common::ImagePyramid& pyramid, float min_gradient);

class TrackingStage {
 public:
  TrackingStage(const common::PinholeCamera& camera, TrackingStageOptions options,
                common::BoundedQueue<FramePtr>* frames, common::BoundedQueue<MappingRequest>* mapping,
                common::BoundedQueue<MappingUpdate>* updates, RunRecorder* recorder,
                const MapIndex* index = nullptr)
      : camera_(camera), options_(options), frames_(frames), mapping_(mapping),
        updates_(updates), recorder_(recorder), index_(index), tracker_(options.tracker),
        replay_tracker_(WithoutRotationRing(options.tracker)),
        initializer_(camera, options.initializer), vignette_(camera, options.vignette) {}

  // Runs until the frame queue is closed and drained; then closes the mapping queue.
  void Run();

 private:
  void HandleUninitialised(const FramePtr& frame);
  // `replaying`: a frame buffered before the two-view start, with its pose interpolated
  // along the two-view motion (when still in the first keyframe's coordinates).
  void TrackFrame(const FramePtr& frame, const common::Rigid3d* interpolated, bool replaying);
  // Asynchronous mode: applies the newest mapping update, if any (deterministic mode takes
  // every answer in order: AwaitReplies).
  bool ReceiveUpdates();
  void SwitchReference(TrackingReferencePtr ref);
  // Takes one mapping answer: its count of keyframes handed on and its snapshot, if any.
  void Apply(const MappingUpdate& up);
  // Asynchronous mode: waits (wait_inside_fraction, keyframe_wait_s) for the pending
  // keyframe; `lost`: the last frame was lost, wait whatever it saw. True when it came.
  bool WaitForKeyframe(bool lost = false);
  // After a loss: relocalises `frame` and continues from the keyframe mapping makes there.
  bool TryRelocalise(const FramePtr& frame);
  // A frame that could not be tracked: relocalisation (when `may_recover`), else counted
  // lost; a long loss starts a sub-map (when `may_start_submap`: not while the frames of a
  // two-view start are replayed).
  void HandleLost(const FramePtr& frame, bool may_recover, bool may_start_submap, const std::string& why);
  // Gives up the lost map: the next frames initialise a new sub-map.
  void StartSubmap(const FramePtr& frame);
  // Deterministic mode: takes mapping's answers until at most `keep` are still due.
  void AwaitReplies(int keep);

  const common::PinholeCamera camera_;
  const TrackingStageOptions options_;
  common::BoundedQueue<FramePtr>* frames_;
  common::BoundedQueue<MappingRequest>* mapping_;
  common::BoundedQueue<MappingUpdate>* updates_;
  RunRecorder* recorder_;
  const MapIndex* index_;
  DirectTracker tracker_;
  // Asynchronous mode, frames buffered before the two-view start: their guesses (the
  // interpolation, constant velocity) are tried without the rotation ring, so the replay
  // ends before a live camera has moved far on.
  DirectTracker replay_tracker_;
  static TrackerOptions WithoutRotationRing(TrackerOptions o) {
    o.ring_rotations_rad.clear();
    return o;
  }
  TwoViewInitializer initializer_;
  VignetteEstimator vignette_;  // fed by every trusted tracked frame, read by both trackers

  // Tracking-thread state.
  std::deque<FramePtr> init_buffer_;  // frames since the two-view reference, without pyramids
  TrackingReferencePtr ref_;
  common::Rigid3d last_from_kf_, prev_from_kf_;
  double last_ts_ = 0.0, prev_ts_ = 0.0;  // timestamps of those two frames
  bool have_prev_ = false;
  float affine_a_ = 1.f, affine_b_ = 0.f;
  float last_inlier_fraction_ = 0.f;  // of the last trusted frame
  bool keyframe_pending_ = false;
  float last_inside_fraction_ = 1.f;  // of the last tracked frame, against the current keyframe
  int keyframe_waits_ = 0;            // asynchronous mode: waits for a new keyframe
  int pending_frames_ = 0;            // frames tracked since the pending keyframe's request
  double last_keyframe_request_s_ = -1.0;  // tracking thread
  int tracked_ = 0;
  int lost_run_ = 0;             // consecutive lost frames
  int suspect_run_ = 0;          // consecutive suspect frames
  int keyframes_handed_on_ = 0;  // keyframes mapping has handed on (its newest answer)
  int replies_due_ = 0;          // deterministic mode: requests mapping has not answered yet
  int start_relocalise_tried_ = 0;  // frames tried against the loaded map before initialising
  double lost_since_s_ = -1.0;      // timestamp of the first frame of the current loss
  bool submap_pending_ = false;     // the next initialisation starts a sub-map
  bool map_built_ = false;          // a map was started (or the loaded one continued)
};

}  // namespace dslam::enode
