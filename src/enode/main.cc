// enode: the exploring node: semi-dense direct monocular SLAM over a recorded sequence or a
// live camera, standalone or joined to an mnode. See docs/enode.md.
#include <malloc.h>

#include <iostream>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "enode/app.h"
#include "enode/app_input.h"
#include "enode/stop_signal.h"

int main(int argc, char** argv) {
  using namespace dslam;
  // Every frame allocates its image pyramid and every keyframe its depth arrays, several MB
  // each: served from freed heap memory instead of fresh mappings that fault in page by page
  // (docs/enode.md, "Where the time goes"). The heap keeps what the run has used at most.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest glibc accepts
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  common::InitLogging(argv[0]);
  enode::AppOptions o;
  bool deterministic = false, asynchronous = false;
  common::FlagParser flags(
      "enode",
      "Exploring node: semi-dense direct monocular SLAM over a recorded sequence or a live\n"
      "camera (--camera), standalone or joined to an mnode (--mnode).\n"
      "Writes to --out: frames.tum (every tracked frame, camera-to-world, TUM format),\n"
      "keyframes.tum, map.ply (semi-dense points in the world), stats.json.\n"
      "Mapping mode: dataset replay is deterministic by default (tracking waits for mapping\n"
      "after every frame, so the same input gives the same output); --realtime switches to\n"
      "asynchronous mapping (tracking never waits; mapping skips frames when behind) unless\n"
      "--deterministic is also given.\n"
      "Live (--camera or --camera-emulate): real time, asynchronous mapping, frames tracking is\n"
      "not ready for are dropped (stats.json dropped_frames), a status line every second; runs\n"
      "until SIGINT/SIGTERM or the camera goes away, then writes everything and exits 0.\n"
      "SIGINT/SIGTERM also end a replay early with all outputs written; a second signal ends\n"
      "the process at once, writing nothing more.\n"
      "Exit codes: 0 ok (also: stopped by a signal, a live camera that went away), 1 error\n"
      "(bad arguments, dataset, camera, calibration, an output that cannot be written, checked\n"
      "at the start; --viewer or --ar-window without a display), 3 refused to start: no two\n"
      "frames with enough parallax (e.g. a static camera), 128 + N: a second signal N.");
  flags.Add("dataset", &o.dataset, "sequence directory (or video file)");
  flags.Add("format", &o.format, "tum | euroc | kitti | folder | video");
  flags.Add("camera", &o.camera,
            "live from this V4L2 device (e.g. /dev/video0) instead of --dataset/--format; "
            "needs --calib for the camera's size");
  flags.Add("camera-size", &o.camera_size, "with --camera: image size WIDTHxHEIGHT the camera must give");
  flags.Add("camera-fps", &o.camera_fps,
            "with --camera: frame rate asked of the camera (it picks the nearest it has; 0 = its default)");
  flags.Add("camera-emulate", &o.camera_emulate,
            "live from a recorded sequence (read with --format, --first/--last/--stride) played "
            "like a camera: at its timestamps from a thread of its own, frames nobody takes in "
            "time lost (for tests, and to try live mode without a camera)");
  flags.Add("camera-emulate-fps", &o.camera_emulate_fps,
            "with --camera-emulate: deliver at this rate instead of the recorded timestamps");
  flags.Add("camera-emulate-vanish-after", &o.camera_emulate_vanish_after,
            "with --camera-emulate: the camera goes away (read error) after this many frames "
            "(-1 = never)");
  flags.Add("record", &o.record,
            "live: save every frame the camera delivered (before undistortion) as a TUM sequence "
            "in this folder (rgb.txt, rgb/, camera.yaml) that replays with --format tum");
  flags.Add("calib", &o.calib,
            "calibration: OpenCV YAML, KITTI calib.txt (P0) or EuRoC sensor.yaml; distorted "
            "input is undistorted (default: the dataset's own, if it has one: calib.txt for "
            "kitti, mav0/cam0/sensor.yaml for euroc, camera.yaml otherwise)");
  flags.Add("out", &o.out, "output directory (created)");
  flags.Add("first", &o.first, "first frame index");
  flags.Add("last", &o.last, "last frame index, inclusive (-1 = to the end)");
  flags.Add("stride", &o.stride,
            "use every N-th frame from --first on, timestamps kept (emulates a lower frame "
            "rate: N times the motion per frame)");
  flags.Add("node-id", &o.node_id, "node id (high 32 bits of keyframe ids, log tag)");
  flags.AddSwitch("realtime", &o.input.realtime, "replay at the recorded frame rate: frames wait for tracking in a queue of 16, "
                  "and one that finds the queue full is dropped");
  flags.AddSwitch("deterministic", &deterministic,
                  "tracking waits for mapping after every frame (default unless --realtime)");
  flags.AddSwitch("async", &asynchronous, "asynchronous mapping even without --realtime");
  flags.AddSwitch("write-keyframes", &o.write_keyframes,
                  "also write keyframes/<id>_{image.png,inv_depth.tiff,variance.tiff}");
  flags.Add("mnode", &o.mnode, "join the mnode at HOST:PORT (default: standalone)");
  flags.Add("listen-host", &o.listen_host, "address peers use to reach this node's merge listener");
  flags.Add("key-file", &o.key_file, "shared key: authenticated mnode and peer links");
  flags.Add("tls-cert", &o.tls.cert_file,
            "TLS for the mnode and peer links (with --tls-key and --tls-ca; docs/faults.md): "
            "this node's certificate, PEM, presented by its merge listener and to servers "
            "that ask for one");
  flags.Add("tls-key", &o.tls.key_file, "TLS: the private key of --tls-cert (PEM, unencrypted)");
  flags.Add("tls-ca", &o.tls.ca_file,
            "TLS: CA certificate(s), PEM: the mnode's and peers' certificates must be signed "
            "by it (peers connecting to the merge listener must present one)");
  flags.AddSwitch("tls-verify-host", &o.tls.verify_host,
                  "TLS: the server's certificate must also name the host connected to "
                  "(subjectAltName IP or DNS entry)");
  flags.Add("linger", &o.linger_s, "with --mnode: seconds to wait after the replay for merges");
  flags.Add("ar-script", &o.ar_script, "AR script: objects to place (see docs/enode.md)");
  flags.Add("ar-out", &o.ar_out, "write headless AR frames (PNG) and objects.csv to this folder");
  flags.AddSwitch("ar", &o.ar, "write headless AR frames to OUT/ar");
  flags.AddSwitch("ar-window", &o.ar_window,
                  "AR window (OpenCV highgui; needs a display): the tracked frame with its "
                  "keyframe's points and every cube, own and peers'; left click places a cube on "
                  "the surface under the cursor, d/Delete removes the selected cube (the newest "
                  "own one unless another was clicked or picked with Tab), +/- resize it, h "
                  "points on/off, q/Esc closes the window (SLAM carries on); stays open after "
                  "the replay until closed");
  flags.Add("dump-keyframes", &o.dump_keyframes,
            "save every finished keyframe (image, inverse depth, variance, features) to this "
            "folder as <node>_<counter>.dkf, for dslam-inspect");
  flags.Add("map-snapshots", &o.map_snapshots,
            "write PNG views of the map (from above and in perspective; own map blue, peers' "
            "other colours) to this folder when a merge is ordered, when the peer's map is "
            "joined, and at the end");
  flags.AddSwitch("viewer", &o.viewer,
                  "live 3D map window (OpenCV viz; needs a display): points and keyframes "
                  "coloured by node, current camera; keys g edges, k keyframes, m points, o "
                  "peers; stays open after the run until closed");
  flags.Add("max-features", &o.max_features, "features per keyframe (at confident depth)");
  flags.Add("feature-max-width", &o.feature_max_width,
            "features are detected on the image halved until it is at most this many pixels "
            "wide (0 = the full image)");
  std::string descriptor = "sift";
  flags.Add("descriptor", &descriptor,
            "keyframe features: sift (default) or orb (docs/descriptors.md); the mnode and "
            "peers take either");
  flags.Add("wire-features", &o.wire.depth.max_features,
            "features a keyframe keeps on the wire to the mnode and peers, strongest first (0 = all)");
  flags.AddSwitch("mnode-pixels", &o.mnode_pixels,
                  "send keyframes to the mnode with their image and depth too (by default it "
                  "gets pose, camera and features with their depth sigma: it matches features, "
                  "never pixels; peers always get image and depth)");
  flags.AddSwitch("peer-descriptors", &o.peer_descriptors,
                  "send keyframes to merged peers with their descriptors (by default peers get "
                  "image, depth and feature points without descriptors: they never match "
                  "received keyframes)");
  flags.Add("wire-descriptor-bits", &o.wire.depth.descriptor_bits,
            "SIFT bits per descriptor component on the wire, 2..8 (8 = exact bytes; ORB is always 32 bytes)");
  bool no_constraints = false, no_relocalise = false;
  flags.AddSwitch("no-constraints", &no_constraints,
                  "no neighbour / loop-closure edges from constraint search (odometry only)");
  flags.AddSwitch("window-constraints", &o.window_constraints,
                  "constraint search also verifies edges to the keyframes the local window "
                  "optimised a keyframe with (by default it leaves them to the window)");
  flags.AddSwitch("no-relocalise", &no_relocalise, "no relocalisation after tracking loss");
  flags.Add("submap-after-lost", &o.tracking.new_submap_after_lost_s,
            "seconds of tracking loss without relocalisation after which the node starts a "
            "new sub-map (own keyframe ids, joined to the rest by the first loop closure "
            "between them); 0 = stay lost");
  flags.Add("save-map", &o.save_map,
            "save this node's map (keyframes with images, exact depth, features, optimised "
            "poses; the pose graph) to this file at the end, and meanwhile every keyframe to "
            "FILE.journal before it is sent, so a crash loses nothing (needs --node-id >= 1)");
  flags.Add("load-map", &o.load_map,
            "at the start, load a map saved with --save-map by the same node and camera (with "
            "the journal of a run that did not finish), and continue it: frames are "
            "relocalised into it before a new map is started");
  flags.Add("load-relocalise-frames", &o.load_relocalise_frames,
            "with --load-map: frames tried against the loaded map before two-view "
            "initialisation starts a new one");
  flags.Add("oracle-poses", &o.oracle_poses,
            "diagnostic, sequences with ground truth only: a TUM file of the true camera poses; "
            "the depth filter observes every frame with parts of its true pose (--oracle-parts), "
            "tracking and its output stay as they are (unless --oracle-tracking)");
  flags.Add("oracle-parts", &o.oracle_parts,
            "with --oracle-poses: rotation (the true rotation), direction (the true translation "
            "direction, tracking's length) or both");
  flags.AddSwitch("oracle-tracking", &o.oracle_tracking,
                  "with --oracle-poses: tracking too aligns every frame with its true rotation "
                  "relative to the keyframe held, translation and brightness estimated");
  flags.Add("pyramid-levels", &o.input.pyramid_levels, "image pyramid levels (tracking)");
  flags.Add("track-finest-level", &o.tracking.tracker.finest_level,
            "finest pyramid level used by tracking (0 = full resolution)");
  flags.Add("keyframe-distance", &o.tracking.keyframe_distance,
            "new keyframe when |t| * mean inverse depth exceeds this");
  flags.Add("keyframe-interval", &o.tracking.keyframe_max_interval_s,
            "new keyframe at least this often, seconds (0 = distance only; default 1 with "
            "--mnode, 0 standalone)");
  flags.Add("track-max-points", &o.mapping.tracking_max_points,
            "points per pyramid level used by tracking (0 = all semi-dense pixels)");
  flags.Add("mapping-lag", &o.tracking.mapping_lag,
            "deterministic replay: a frame is tracked against the depth mapping left this many "
            "frames before the last (tracking and mapping then overlap; 0 = lock-step)");
  flags.Add("mapping-refresh", &o.mapping.refresh_every,
            "regularise the depth and hand it to tracking after every this many frames "
            "(a keyframe's always; 1 = every frame)");
  flags.Add("track-iterations", &o.tracking.tracker.max_iterations,
            "Levenberg-Marquardt iterations per pyramid level");
  double min_baseline = o.mapping.depth.min_relative_baseline;
  flags.Add("min-stereo-baseline", &min_baseline,
            "depth filter: skip frames whose |t| * mean inverse depth is below this");
  double sigma_epl = o.mapping.depth.stereo.sigma_epl_px;
  flags.Add("sigma-epl", &sigma_epl, "depth filter: epipolar line position error, px");
  flags.Add("init-refinements", &o.mapping.init_refinements,
            "two-view start: direct-alignment refinements of the essential-matrix pose");
  flags.Add("init-parallax", &o.tracking.initializer.min_parallax_deg,
            "two-view start: median triangulation angle needed, degrees");
  flags.Add("init-leaving-parallax", &o.tracking.initializer.fallback_parallax_deg,
            "two-view start: the angle that is enough once most of the first frame's corners "
            "have left the view (fast, turning or forward motion), degrees");
  flags.Add("init-last-chance-parallax", &o.tracking.initializer.last_chance_parallax_deg,
            "two-view start: a first frame whose corners are lost before enough parallax "
            "starts the map from its best view if that has at least this angle, degrees "
            "(instead of starting over from a new first frame)");
  flags.Add("init-leaving-fraction", &o.tracking.initializer.fallback_tracked_fraction,
            "two-view start: the view counts as leaving below this fraction of the first "
            "frame's corners still tracked");
  double var_growth = o.mapping.depth.prediction_var_growth;
  flags.Add("depth-var-growth", &var_growth,
            "depth filter: prior variance inflation per observation");
  flags.Add("depth-converged-stride", &o.mapping.depth.converged_stride,
            "depth filter: a long-consistent pixel is searched in one of this many frames "
            "(1 = every frame)");
  double sigma_intensity = o.tracking.tracker.sigma_intensity;
  flags.Add("track-sigma", &sigma_intensity, "image noise assumed by tracking, grey levels");
  flags.Add("window-keyframes", &o.mapping.window_keyframes,
            "local photometric bundle adjustment over this many keyframes (0 = off)");
  flags.Add("window-points", &o.mapping.window.points_per_keyframe,
            "local window: points per keyframe");
  flags.Add("window-iterations", &o.mapping.window.max_iterations,
            "local window: Levenberg-Marquardt iterations per solve");
  flags.Add("window-pending", &o.mapping.window_pending,
            "local window: finished keyframes refined again before they are handed on");
  flags.Add("window-max-gap", &o.mapping.window.max_target_gap,
            "local window: a point is observed only in keyframes this close to its host (0 = all)");
  flags.Add("window-frame-gap", &o.mapping.window.frame_max_gap,
            "local window: the new frame sees only the points of its newest this many keyframes (0 = all)");
  flags.Add("window-prior-scale", &o.mapping.window.prior_variance_scale,
            "local window: multiplier of the depth filter's variance in each point's prior "
            "(1: the window hardly moves the depth)");
  bool no_window_depth_field = false;
  flags.AddSwitch("no-window-depth-field", &no_window_depth_field,
                  "local window: the rest of a keyframe's depth follows its refined points by "
                  "their median change alone, not by a field over the image and the depth "
                  "(with --window-prior-scale 1: the window before 2026-12-25, docs/enode.md)");
  double window_max_sigma = o.mapping.window.max_relative_sigma;
  flags.Add("window-max-sigma", &window_max_sigma,
            "local window: points need inverse-depth sigma below this fraction of it");
  bool no_affine = false;
  flags.AddSwitch("no-affine", &no_affine, "do not estimate affine brightness in tracking");
  bool vignette = false;
  flags.AddSwitch("vignette", &vignette,
                  "learn the camera's vignetting while tracking and divide it out (for a "
                  "handheld or turning camera whose lens darkens the corners; not for forward "
                  "driving, docs/enode.md)");
  bool no_lens_calibration = false;
  flags.AddSwitch("no-lens-calibration", &no_lens_calibration,
                  "replay: do not estimate the radial distortion the calibration leaves in the "
                  "images from the first frames (when one is learnt, OUT/calibration_learnt.yaml "
                  "holds the calibration with it; docs/enode.md, \"Lens self-calibration\")");
  flags.Add("lens-min-turn", &o.lens.min_rotation_deg,
            "replay: the lens is estimated only when the camera turns at least this many "
            "degrees over the first frames");
  const common::Status st = flags.Parse(argc, argv);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!st.ok()) {
    std::cerr << "enode: " << st.message() << "\n\n" << flags.Help();
    return enode::kExitError;
  }
  if (descriptor == "sift" || descriptor == "orb") {
    o.descriptor = descriptor == "orb" ? common::DescriptorType::kOrb : common::DescriptorType::kSift;
  } else {
    std::cerr << "enode: --descriptor must be sift or orb, not '" << descriptor << "'\n";
    return enode::kExitError;
  }
  o.tracking.tracker.sigma_intensity = static_cast<float>(sigma_intensity);
  o.mapping.depth.min_relative_baseline = static_cast<float>(min_baseline);
  o.mapping.depth.stereo.sigma_epl_px = static_cast<float>(sigma_epl);
  o.mapping.depth.prediction_var_growth = static_cast<float>(var_growth);
  o.tracking.tracker.estimate_affine = !no_affine;
  o.mapping.window_depth_field = !no_window_depth_field;
  o.tracking.vignette.enabled = vignette;
  o.lens_calibration = !no_lens_calibration;
  o.mapping.window.max_relative_sigma = static_cast<float>(window_max_sigma);
  if (!o.mapping.window.Check()) {
    std::cerr << "enode: --window-points, --window-iterations and --window-max-sigma must be "
                 "positive\n";
    return enode::kExitError;
  }
  if (o.calib.empty() && o.camera.empty()) {
    o.calib = enode::DatasetCalibration(enode::ReplayFolder(o), o.format);
    if (!o.calib.empty())
      DSLAM_LOG(INFO, "app") << "calibration " << o.calib << " (the dataset's own; --calib takes another)";
  }
  o.constraints = !no_constraints;
  o.relocalise = !no_relocalise;
  if (deterministic && o.live()) {
    std::cerr << "enode: --deterministic is for dataset replay: a live camera does not wait for mapping\n";
    return enode::kExitError;
  }
  o.deterministic = deterministic || (!o.input.realtime && !asynchronous);
  // Keyframes spread over time are what the mnode matches; alone, distance decides.
  if (!flags.WasSet("keyframe-interval") && o.mnode.empty()) o.tracking.keyframe_max_interval_s = 0;
  if (const common::Status s = enode::InstallStopHandlers(); !s.ok()) {
    std::cerr << "enode: " << s.message() << "\n";
    return enode::kExitError;
  }
  return enode::RunApp(o);
}
