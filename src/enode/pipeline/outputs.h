// Files an enode run leaves in --out: frames.tum (every tracked frame, camera-to-world),
// keyframes.tum, map.ply (semi-dense points in the world) and stats.json.
#pragma once

#include <map>
#include <string>

#include "common/core/status.h"
#include "common/io/trajectory_io.h"
#include "enode/pipeline/run_recorder.h"

namespace dslam::enode {

struct RunSummary {
  double elapsed_s = 0.0;  // the whole run, with the lens self-calibration before it
  // The lens self-calibration (app.cc; 0 / false / empty when it did not run): its time, the
  // radial term estimated, whether it was added to the calibration, and what it found.
  double lens_calibration_s = 0.0;
  double lens_k1 = 0.0;
  bool lens_applied = false;
  std::string lens_message;
  // Frames the input delivered; of those, frames tracking was not ready for (realtime and
  // live input): frames_delivered = frames_in + dropped_frames.
  int frames_delivered = 0;
  int dropped_frames = 0;
  // Live input: frames lost at the camera before delivery; --record: frames recorded / not.
  int camera_missed = 0;
  int recorded_frames = 0, unrecorded_frames = 0;
  // Why the input ended: "end" (of the sequence), "signal" (SIGINT / SIGTERM), "camera gone".
  std::string input_end = "end";
  bool deterministic = true;
  // Also write keyframes/<local id>_{image.png,inv_depth.tiff,variance.tiff}.
  bool write_keyframes = false;
  // Collaboration (0 when standalone): encoded keyframe sizes and traffic.
  double keyframe_bytes_median = 0, keyframe_bytes_p95 = 0;  // to the mnode
  double peer_keyframe_bytes_median = 0;  // to peers (with image and depth)
  double bytes_per_s = 0;  // to the mnode and peers, over the run
  double bytes_to_mnode = 0, bytes_to_peers = 0;  // per link, over the run
  int merges = 0;
  size_t peer_keyframes = 0;
  // Edges the mnode verified between the merged maps after the merges, and how far the
  // joined graph moved the merges since their decisions (the largest over the peers, in
  // this map's units and degrees).
  int inter_map_edges = 0;
  double merge_moved = 0, merge_moved_deg = 0;
  // Constraint search: extra pose-graph edges (neighbours + loop closures), loop closures.
  int constraints = 0;
  int loop_closures = 0;
  // Keyframes of a map loaded at the start (--load-map).
  int loaded_keyframes = 0;
};

// World-from-camera of every tracked frame by frame index: its pose tracked against its
// keyframe A, composed with A's final pose, plus a share of the correction the optimisation
// made between A and the next keyframe B (the one made from a frame tracked against A),
// growing linearly in time from none at A to all of it at B, so that a frame that became a
// keyframe has that keyframe's pose and the frames between follow the optimised keyframes.
std::map<int, common::Sim3d> FramePoses(const RunSnapshot& snapshot, uint32_t part = 0);
// Camera-to-world trajectory of the tracked frames (FramePoses).
// `part` 0: the node's first map and everything joined to it; a sub-map's map id: that
// sub-map while it is not joined (its own frame).
common::Trajectory FrameTrajectory(const RunSnapshot& snapshot, uint32_t part = 0);
common::Trajectory KeyframeTrajectory(const RunSnapshot& snapshot, uint32_t part = 0);


// Creates `dir` and writes and removes a file in it: a run refuses to start rather than
// fail at the end.
common::Status CheckOutputDir(const std::string& dir, const std::string& what);

common::Status WriteRunOutputs(const RunSnapshot& snapshot, const RunSummary& summary,
                               const std::string& out_dir);

}  // namespace dslam::enode
