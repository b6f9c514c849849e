// The enode in standalone mode: options and the one place where the pipeline threads
// (input, tracking, mapping, constraint search, optimisation) and their queues are wired.
#pragma once

#include <string>

#include "common/core/status.h"
#include "common/map/map_types.h"
#include "common/net/tls.h"
#include "common/wire/codec.h"
#include "enode/pipeline/input_stage.h"
#include "enode/pipeline/mapping_stage.h"
#include "enode/pipeline/tracking_stage.h"
#include "enode/tracking/lens_self_calibration.h"

namespace dslam::enode {

struct AppOptions {
  std::string dataset;
  std::string format;
  std::string calib;
  std::string out;
  int first = 0;
  int last = -1;
  int stride = 1;  // every stride-th frame (emulates a lower frame rate)
  int node_id = 0;
  bool deterministic = true;
  bool write_keyframes = false;
  // Live input instead of --dataset (docs/enode.md, "Live camera"): a V4L2 device, or a
  // recorded sequence (read with `format`, first/last/stride) played like a camera: at its
  // frame rate (or `camera_emulate_fps`) from a thread of its own, vanishing after
  // `camera_emulate_vanish_after` frames if >= 0. Live runs are real time: asynchronous
  // mapping whatever `deterministic` says, frames tracking is not ready for are dropped.
  std::string camera;
  std::string camera_size = "640x480";
  double camera_fps = 30;
  std::string camera_emulate;
  double camera_emulate_fps = 0;  // 0 = the recorded timestamps
  int camera_emulate_vanish_after = -1;
  // Saves every frame the live input delivered as a TUM sequence in this folder.
  std::string record;
  bool live() const { return !camera.empty() || !camera_emulate.empty(); }
  // Collaboration: the mnode to join (host:port; empty = standalone), where peers reach this
  // node's merge listener, and how long to wait after the replay for merges to complete.
  std::string mnode;
  std::string listen_host = "127.0.0.1";
  double linger_s = 20.0;
  std::string key_file;  // shared key for the mnode and peer links (see docs/faults.md)
  // TLS files for the mnode and peer links (docs/faults.md, "TLS"): all three or none.
  common::TlsOptions tls;
  // AR: objects placed by script; headless frames to `ar_out` (or OUT/ar with `ar`); the
  // interactive window (docs/merge.md, AR), which stays open after the replay until closed.
  std::string ar_script;
  std::string ar_out;
  bool ar = false;
  bool ar_window = false;
  // Seeing the map (docs/viewer.md): keyframe files for dslam-inspect, PNG map views at
  // merges and at the end, the live 3D window.
  std::string dump_keyframes;
  std::string map_snapshots;
  bool viewer = false;
  // Keyframe features (what the mnode matches): enough that a quarter of a view shared
  // with another node yields a verified overlap. SIFT or ORB (docs/descriptors.md: what
  // each costs on the wire and in time, and what it finds); the mnode indexes each node's
  // keyframes by the type they carry.
  int max_features = 600;
  // Detect on the image halved until it is at most this wide (0: the full image): SIFT
  // doubles its input first, and a wide camera's full-size pyramid cost more than all of
  // mapping (docs/enode.md, "Constraint search").
  int feature_max_width = 1000;
  common::DescriptorType descriptor = common::DescriptorType::kSift;
  // Keyframes on the wire (to the mnode and peers): the strongest `max_features` features,
  // SIFT components on `descriptor_bits` (common/wire/keyframe_codec.h for the rest).
  common::CodecOptions wire;
  // The mnode gets the image and depth too (it never uses them; peers always get them).
  bool mnode_pixels = false;
  // Peers get the descriptors too (they never match them).
  bool peer_descriptors = false;
  // Constraint search: neighbour and loop-closure edges for every keyframe; relocalisation
  // against the keyframes after a tracking loss.
  bool constraints = true;
  // Also edges to the keyframes the local window optimised a keyframe with (by default
  // none: the window measured them on the same images, docs/enode.md "Constraint search").
  bool window_constraints = false;
  bool relocalise = true;
  // The node's own map on disk (docs/enode.md, "Saving and loading the map"): written at
  // the end of the run / read at the start, then the first `load_relocalise_frames` frames
  // are relocalised into it before a new map would be started. Both need a node id >= 1.
  std::string save_map;
  std::string load_map;
  int load_relocalise_frames = 30;
  // Diagnostic for sequences with ground truth (enode/pipeline/pose_oracle.h): a TUM file of
  // the true camera poses, and which parts of them the depth filter observes with.
  std::string oracle_poses;
  std::string oracle_parts = "rotation";
  // ... and tracking aligns every frame with the true rotation held (the rest estimated).
  bool oracle_tracking = false;
  // Replay: the radial distortion the calibration leaves in the images, estimated from the
  // first frames and added to the calibration (docs/enode.md, "Lens self-calibration").
  // Not for live input or a loaded map (its keyframes were made with the calibration as is).
  bool lens_calibration = true;
  LensSelfCalibrationOptions lens;
  InputStageOptions input;
  TrackingStageOptions tracking;
  MappingStageOptions mapping;

  common::Status Check() const;
};

// Exit codes of RunApp (documented in --help).
constexpr int kExitOk = 0;
constexpr int kExitError = 1;
constexpr int kExitNotInitialised = 3;

// Runs the whole sequence; returns an exit code. Errors are logged.
int RunApp(const AppOptions& options);

}  // namespace dslam::enode
