#include "enode/app.h"

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include "common/camera/calibration_io.h"
#include "common/core/logging.h"
#include "common/core/percentile.h"
#include "common/wire/messages.h"
#include "enode/app_collab.h"
#include "enode/app_input.h"
#include "enode/pipeline/backend_stages.h"
#include "enode/pipeline/map_store.h"
#include "enode/pipeline/outputs.h"
#include "enode/pipeline/record_stage.h"
#include "enode/pipeline/status_line.h"
#include "enode/stop_signal.h"
#include "enode/viewer/ar_window.h"
#include "enode/viewer/map_visuals.h"

namespace dslam::enode {
namespace {

// Frames a --realtime replay may queue for tracking before it drops one (1.6 s at KITTI's
// 10 Hz, 0.53 s at 30 Hz: the burst after a two-view start at 30 Hz was 5 frames beyond 8).
constexpr size_t kRealtimeReplayQueue = 16;

// The AR window's view of tracking, called on the window thread only: the latest tracked
// frame, with its keyframe's points converted once per tracking snapshot.
class ArFrameSource {
 public:
  explicit ArFrameSource(const RunRecorder* recorder) : recorder_(recorder) {}
  std::optional<ArLiveFrame> operator()() {
    const std::optional<TrackedView> view = recorder_->CurrentView();
    if (!view || !view->frame || !view->reference) return std::nullopt;
    if (view->reference != reference_) {
      reference_ = view->reference;
      points_ = std::make_shared<const std::vector<Eigen::Vector3d>>(ReferencePoints(*reference_));
    }
    ArLiveFrame f;
    f.index = view->frame->index;
    f.timestamp_s = view->frame->timestamp_s;
    f.grey = view->frame->image;
    f.keyframe = reference_->id;
    f.map_from_kf = reference_->world_from_kf;
    f.frame_from_kf = view->frame_from_kf;
    f.points_in_kf = points_;
    return f;
  }

 private:
  const RunRecorder* recorder_;
  TrackingReferencePtr reference_;
  std::shared_ptr<const std::vector<Eigen::Vector3d>> points_;
};

// Stops the AR window before the collaboration thread it sends edits to goes away.
struct StopArWindowOnExit {
  ArWindow* window;
  ~StopArWindowOnExit() { window->Stop(); }
};

// Outputs are checked before any work: a run that could not write them refuses to start.
common::Status CheckOutputs(const AppOptions& options) {
  DSLAM_RETURN_IF_ERROR(CheckOutputDir(options.out, "--out"));
  if (!options.save_map.empty()) {
    const std::string dir = std::filesystem::path(options.save_map).parent_path().string();
    DSLAM_RETURN_IF_ERROR(CheckOutputDir(dir.empty() ? "." : dir, "--save-map"));
  }
  if (!options.record.empty()) DSLAM_RETURN_IF_ERROR(CheckOutputDir(options.record, "--record"));
  return common::Status::Ok();
}

// TLS files are checked before anything else is read: a bad one stops the node at once.
// Null without --tls-*.
common::Result<std::shared_ptr<common::TlsContext>> LoadTls(const AppOptions& options) {
  if (!options.tls.enabled()) return std::shared_ptr<common::TlsContext>();
  auto loaded = common::TlsContext::Load(options.tls, common::TlsUse::kAcceptAndConnect);
  if (!loaded.ok()) return common::Status::Error("TLS: " + loaded.message());
  if (options.mnode.empty())
    DSLAM_LOG(WARNING, "app") << "--tls-* without --mnode: standalone, no links to protect";
  return std::move(loaded).value();
}

// The input's calibration, checked against the images it delivers.
common::Result<common::PinholeCamera> LoadCamera(const AppOptions& options, const AppInput& source) {
  const cv::Size size = source.reader->image_size();
  common::Result<common::PinholeCamera> camera =
      common::LoadCalibration(options.calib, size.width, size.height);
  if (!camera.ok()) return common::Status::Error("bad calibration: " + camera.message());
  if (camera->width != size.width || camera->height != size.height)
    return common::Status::Error("calibration is for " + std::to_string(camera->width) + "x" +
                                 std::to_string(camera->height) +
                                 (options.live() ? " but the camera delivers " : " but the images are ") +
                                 std::to_string(size.width) + "x" + std::to_string(size.height));
  if (const common::Status s = camera->Check(); !s.ok())
    return common::Status::Error("bad calibration: " + s.message());
  return camera;
}

// The collaboration thread's options: links, AR script, linger.
common::Result<CollabHubOptions> MakeCollabOptions(const AppOptions& options,
                                                   std::shared_ptr<common::TlsContext> tls) {
  CollabHubOptions collab;
  collab.node_id = static_cast<uint32_t>(options.node_id);
  collab.link.mnode = options.mnode;
  collab.link.listen_host = options.listen_host;
  collab.link.key_file = options.key_file;
  collab.link.tls = std::move(tls);
  collab.link.codec = options.wire;
  collab.link.mnode_pixels = options.mnode_pixels;
  collab.link.peer_descriptors = options.peer_descriptors;
  collab.linger_s = options.mnode.empty() ? 0.0 : options.linger_s;
  if (!options.ar_script.empty()) {
    auto script = ReadArScript(options.ar_script);
    if (!script.ok()) return script.status();
    collab.ar_script = std::move(*script);
  }
  return collab;
}

// --save-map: the map file is brought up to date now (the loaded map, journal included)
// and a fresh journal beside it takes every keyframe before it is sent anywhere. Null
// without --save-map.
common::Result<std::unique_ptr<common::MapJournal>> StartJournal(const AppOptions& options,
                                                                 const std::optional<common::SavedMap>& loaded) {
  if (options.save_map.empty()) return std::unique_ptr<common::MapJournal>();
  const std::string journal_path = common::MapJournalPath(options.save_map);
  if (!loaded && std::filesystem::exists(journal_path))
    return common::Status::Error(journal_path + " holds the map of a run that did not finish: continue it "
                                 "with --load-map " + options.save_map + ", or delete the journal");
  if (loaded)
    if (const common::Status s = common::WriteMapFile(*loaded, options.save_map); !s.ok())
      return common::Status::Error("cannot save the map: " + s.message());
  auto created = common::MapJournal::Create(journal_path, static_cast<uint32_t>(options.node_id));
  if (!created.ok()) return common::Status::Error("cannot start the map journal: " + created.message());
  return std::move(created).value();
}

// --record: every frame the camera delivers, before undistortion, with the calibration.
// Null without --record.
common::Result<std::unique_ptr<RecordStage>> StartRecording(const AppOptions& options, const AppInput& source,
                                                            const common::PinholeCamera& camera) {
  if (options.record.empty()) return std::unique_ptr<RecordStage>();
  RecordStageOptions r;
  r.dir = options.record;
  r.source = source.name;
  return RecordStage::Start(r, camera);
}

// The keyframes' features (--descriptor, --max-features).
common::FeatureExtractionOptions FeatureOptions(const AppOptions& options) {
  common::FeatureExtractionOptions f;
  f.type = options.descriptor;
  f.max_features = options.max_features;
  f.max_detections = 4 * options.max_features;
  f.max_width = options.feature_max_width;
  return f;
}

// The run's one-line summary in the log.
void LogRunEnd(const RunSnapshot& snapshot, const RunSummary& summary, const std::string& out) {
  const std::vector<double>& ms = snapshot.tracking_ms;
  DSLAM_LOG(INFO, "app") << "done in " << summary.elapsed_s << " s: " << snapshot.frames_in << " frames in, "
                         << snapshot.frames.size() << " tracked, " << snapshot.keyframes.size()
                         << " keyframes, " << snapshot.tracking_lost << " lost, " << snapshot.relocalisations
                         << " relocalised, " << summary.constraints << " constraints ("
                         << summary.loop_closures << " loop closures), tracking median "
                         << common::Percentile(ms, 0.5) << " ms, p95 " << common::Percentile(ms, 0.95)
                         << " ms, " << summary.dropped_frames << " frames dropped; outputs in " << out;
}

// The loaded keyframes are this node's map: in the pose graph, the outputs, the
// relocalisation index and (with --mnode) the mnode's database, which drops duplicates.
struct LoadedMapSinks {
  MapIndex* index;
  RunRecorder* recorder;
  MapVisuals* visuals;
  CollabHub* hub;
  OptimisationStage* optimisation;
};
void RestoreLoadedMap(common::SavedMap map, const std::string& path, common::KeyframeId first_new,
                      const LoadedMapSinks& to) {
  int indexed = 0;
  std::vector<common::KeyframePtr> restored;
  for (common::Keyframe& kf : map.keyframes) {
    auto ptr = std::make_shared<const common::Keyframe>(std::move(kf));
    if (const common::Status s = to.index->Restore(ptr); s.ok()) {
      ++indexed;
    } else {
      DSLAM_LOG(WARNING, "app") << "loaded keyframe not usable for relocalisation: " << s.message();
    }
    to.recorder->AddKeyframe(ptr);
    to.visuals->OnOwnKeyframe(ptr);
    to.hub->OnOwnKeyframe(ptr);
    restored.push_back(std::move(ptr));
  }
  to.optimisation->Restore(std::move(map.pose_graph), restored);
  to.hub->OnOwnGraph(to.optimisation->graph());
  DSLAM_LOG(INFO, "app") << "loaded map " << path << ": " << restored.size() << " keyframes (" << indexed
                         << " indexed for relocalisation), " << to.optimisation->graph().edges.size()
                         << " pose-graph edges; new keyframes from " << first_new.ToString();
}

// --save-map at the end: the whole map to the file, which then makes the journal redundant.
common::Status SaveMapAndDropJournal(const RunSnapshot& snapshot, const common::PoseGraph& graph,
                                     const AppOptions& options, std::unique_ptr<common::MapJournal>* journal) {
  DSLAM_RETURN_IF_ERROR(SaveMap(snapshot, graph, static_cast<uint32_t>(options.node_id), options.save_map));
  const std::string journal_path = (*journal)->path();
  journal->reset();
  std::error_code ec;
  std::filesystem::remove(journal_path, ec);
  return common::Status::Ok();
}

}  // namespace

common::Status AppOptions::Check() const {
  const int inputs = !dataset.empty() + !camera.empty() + !camera_emulate.empty();
  if (inputs == 0) return common::Status::Error("--dataset (or --camera, --camera-emulate) is required");
  if (inputs > 1)
    return common::Status::Error("--dataset, --camera and --camera-emulate are mutually exclusive: give one");
  if (!camera.empty() && !format.empty())
    return common::Status::Error("--camera replaces --dataset and --format: drop --format");
  if (camera.empty() && format.empty()) return common::Status::Error("--format is required");
  if (!camera.empty()) {
    int width = 0, height = 0;
    DSLAM_RETURN_IF_ERROR(ParseImageSize(camera_size, &width, &height));
    if (!(camera_fps >= 0)) return common::Status::Error("--camera-fps must be >= 0 (0 = the camera's default)");
  }
  if (!(camera_emulate_fps >= 0))
    return common::Status::Error("--camera-emulate-fps must be >= 0 (0 = the recorded timestamps)");
  if (camera_emulate_vanish_after < -1)
    return common::Status::Error("--camera-emulate-vanish-after must be -1 (never) or >= 0");
  if (!record.empty() && !live())
    return common::Status::Error("--record saves a live camera's frames: it needs --camera or --camera-emulate");
  if (live() && (ar || !ar_out.empty()))
    return common::Status::Error("--ar and --ar-out draw the frames after the run from the input, which a "
                                 "camera cannot give again: use --ar-window, or --record and replay the "
                                 "recording with --ar");
  if (calib.empty())
    return common::Status::Error("--calib is required: the dataset has no calibration file of its own (calib.txt, mav0/cam0/sensor.yaml or camera.yaml)");
  if (out.empty()) return common::Status::Error("--out is required");
  if (node_id < 0) return common::Status::Error("--node-id must be >= 0");
  if ((!save_map.empty() || !load_map.empty()) &&
      !common::IsValidNodeId(static_cast<uint32_t>(node_id)))
    return common::Status::Error("--save-map and --load-map need --node-id in 1.." +
                                 std::to_string(common::kMaxNodeId) +
                                 " (map files hold node-qualified keyframe ids)");
  if (!load_map.empty() && !relocalise)
    return common::Status::Error("--load-map continues the map by relocalisation: drop --no-relocalise");
  if (load_relocalise_frames < 1) return common::Status::Error("--load-relocalise-frames must be >= 1");
  DSLAM_RETURN_IF_ERROR(lens.Check());
  if (!(tracking.new_submap_after_lost_s >= 0))
    return common::Status::Error("--submap-after-lost must be >= 0 seconds");
  if (wire.depth.max_features < 0) return common::Status::Error("--wire-features must be >= 0 (0 = all)");
  if (wire.depth.descriptor_bits < 2 || wire.depth.descriptor_bits > 8)
    return common::Status::Error("--wire-descriptor-bits must be in 2..8");
  {
    const InitializerOptions& init = tracking.initializer;
    const auto angle = [](double deg) { return deg > 0.0 && deg < 90.0; };
    if (!angle(init.min_parallax_deg) || !angle(init.fallback_parallax_deg) ||
        !angle(init.last_chance_parallax_deg))
      return common::Status::Error(
          "--init-parallax, --init-leaving-parallax and --init-last-chance-parallax must be "
          "angles in (0, 90) degrees");
  }
  if (!oracle_poses.empty())
    if (const common::Result<OracleParts> parts = ParseOracleParts(oracle_parts); !parts.ok())
      return common::Status::Error("--oracle-parts: " + parts.message());
  if (oracle_tracking && oracle_poses.empty())
    return common::Status::Error("--oracle-tracking needs --oracle-poses");
  if (input.pyramid_levels < 2 || input.pyramid_levels > 7)
    return common::Status::Error("--pyramid-levels must be in [2, 7]");
  if (tls.verify_host && !tls.enabled())
    return common::Status::Error("--tls-verify-host needs TLS (--tls-cert, --tls-key, --tls-ca)");
  return common::Status::Ok();
}

int RunApp(const AppOptions& options) {
  const common::Status check = options.Check();
  if (!check.ok()) {
    DSLAM_LOG(ERROR, "app") << check.message();
    return kExitError;
  }
  common::SetLogNodeId(options.node_id);
  if (const common::Status s = CheckOutputs(options); !s.ok()) {
    DSLAM_LOG(ERROR, "app") << s.message();
    return kExitError;
  }
  const bool live = options.live();
  const bool deterministic = options.deterministic && !live;  // a camera does not wait
  common::Result<std::shared_ptr<common::TlsContext>> tls = LoadTls(options);
  if (!tls.ok()) {
    DSLAM_LOG(ERROR, "app") << tls.message();
    return kExitError;
  }
  common::Result<AppInput> opened = OpenAppInput(options);
  if (!opened.ok()) {
    DSLAM_LOG(ERROR, "app") << (!options.camera.empty()           ? "cannot use the camera: "
                                : !options.camera_emulate.empty() ? "cannot open the emulated camera: "
                                                                  : "cannot open dataset: ")
                            << opened.message();
    return kExitError;
  }
  AppInput source = std::move(opened).value();
  common::Result<common::PinholeCamera> camera = LoadCamera(options, source);
  if (!camera.ok()) {
    DSLAM_LOG(ERROR, "app") << camera.message();
    return kExitError;
  }
  double lens_s = 0.0;  // counted in the run's elapsed time
  std::optional<LensSelfCalibrationResult> lens;
  if (options.lens_calibration && !live && options.load_map.empty()) {
    const auto lens_t0 = std::chrono::steady_clock::now();
    lens = CalibrateLens(options, *camera, &source);
    lens_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - lens_t0).count();
    DSLAM_LOG(INFO, "app") << "lens self-calibration (" << lens_s << " s): " << lens->message;
    if (lens->applied) {
      *camera = WithRadialCorrection(*camera, lens->k1);
      // For later runs of the same camera, live ones included (which do not learn it).
      const std::string learnt = options.out + "/calibration_learnt.yaml";
      if (const common::Status s = common::WriteOpenCvYaml(*camera, learnt); !s.ok())
        DSLAM_LOG(WARNING, "app") << "cannot write " << learnt << ": " << s.message();
      else
        DSLAM_LOG(INFO, "app") << "the calibration with the learnt term: " << learnt;
    }
  }
  const common::PinholeCamera slam_camera = camera->Undistorted();
  DSLAM_LOG(INFO, "app") << "camera " << camera->ToString() << ", "
                         << (source.reader->size() >= 0 ? std::to_string(source.reader->size()) : "?")
                         << " frames, " << (deterministic ? "deterministic" : "asynchronous")
                         << " mapping" << (live ? ", live from " + source.name : std::string());
  if (!options.camera.empty() && options.camera_fps > 0 && source.live->fps() > 0 &&
      std::abs(source.live->fps() - options.camera_fps) > 0.5)
    DSLAM_LOG(WARNING, "app") << "camera " << source.name << " runs at " << source.live->fps()
                              << " fps, not the asked " << options.camera_fps;
  common::Result<std::unique_ptr<RecordStage>> started_record = StartRecording(options, source, *camera);
  if (!started_record.ok()) {
    DSLAM_LOG(ERROR, "app") << started_record.message();
    return kExitError;
  }
  std::unique_ptr<RecordStage> record = std::move(started_record).value();
  std::optional<common::SavedMap> loaded;
  if (!options.load_map.empty()) {
    common::Result<common::SavedMap> map =
        LoadMap(options.load_map, static_cast<uint32_t>(options.node_id), slam_camera);
    if (!map.ok()) {
      DSLAM_LOG(ERROR, "app") << "cannot load the map: " << map.message();
      return kExitError;
    }
    loaded = std::move(*map);
  }

  // Queues joining the threads.
  // Room for two frames: live, tracking works on the newest (drops, not latency); in
  // replay the reader stays a frame ahead of tracking. A longer replay queue only held more
  // pyramids alive, whose first-touch page faults took CPU from tracking and mapping
  // (docs/enode.md, "Where the time goes"). A --realtime replay is paced, so its reader
  // cannot run ahead: its queue absorbs tracking's bursts instead (the frames buffered
  // during the two-view start are tracked at once after it), which it would otherwise drop.
  common::BoundedQueue<FramePtr> frames(options.input.realtime && !live ? kRealtimeReplayQueue : 2);
  common::BoundedQueue<MappingRequest> mapping_in(deterministic ? 2 : 4);
  common::BoundedQueue<MappingUpdate> updates(2);
  common::BoundedQueue<FinishedKeyframe> keyframes(16);
  // Constraint search's keyframes, and the collaboration thread's loop closures and peer
  // graphs, to the optimisation thread (the one writer of every pose graph).
  common::BoundedQueue<OptimisationInput> constrained(16);
  RunRecorder recorder;

  TrackingStageOptions tracking_options = options.tracking;
  tracking_options.deterministic = deterministic;
  MappingStageOptions mapping_options = options.mapping;
  mapping_options.node_id = static_cast<uint32_t>(options.node_id);
  mapping_options.deterministic = deterministic;
  mapping_options.first_local_id = loaded ? NextLocalId(*loaded) : 0;
  mapping_options.first_submap = loaded ? NextSubmap(*loaded) : 1;
  if (!options.oracle_poses.empty()) {
    common::Result<common::Trajectory> truth = common::ReadTumTrajectory(options.oracle_poses);
    if (!truth.ok() || truth->empty()) {
      DSLAM_LOG(ERROR, "app") << "--oracle-poses " << options.oracle_poses << ": "
                              << (truth.ok() ? "no poses" : truth.message());
      return kExitError;
    }
    mapping_options.oracle = std::make_shared<const PoseOracle>(
        std::move(*truth), *ParseOracleParts(options.oracle_parts));
    DSLAM_LOG(WARNING, "app") << "diagnostic: the depth filter observes with the true "
                              << options.oracle_parts << " of " << mapping_options.oracle->size()
                              << " poses from "
                              << options.oracle_poses << " (--oracle-poses)";
    if (options.oracle_tracking) {
      tracking_options.rotation_oracle = mapping_options.oracle;
      DSLAM_LOG(WARNING, "app") << "diagnostic: tracking holds the true rotation (--oracle-tracking)";
    }
  }
  tracking_options.start_relocalise_frames = loaded ? options.load_relocalise_frames : 0;
  InputStageOptions input_options = options.input;
  input_options.live = live;

  common::Result<CollabHubOptions> collab_options = MakeCollabOptions(options, *tls);
  if (!collab_options.ok()) {
    DSLAM_LOG(ERROR, "app") << collab_options.message();
    return kExitError;
  }
  CollabHubOptions collab = std::move(collab_options).value();
  MapVisuals visuals;
  {
    MapVisualsOptions v;
    v.node_id = collab.node_id;
    v.dump_keyframes_dir = options.dump_keyframes;
    v.snapshots_dir = options.map_snapshots;
    v.viewer = options.viewer;
    v.current_camera = [&recorder] { return recorder.CurrentCamera(); };
    if (const common::Status s = visuals.Start(v); !s.ok()) {
      DSLAM_LOG(ERROR, "app") << s.message();
      return kExitError;
    }
  }
  // The AR window takes the hub's map updates (so it outlives the hub) and sends it the
  // user's edits (so it is stopped before the hub goes).
  ArWindow ar_window;
  const bool show_map = visuals.active(), show_ar = options.ar_window;
  if (show_map || show_ar)
    collab.on_map_update = [&visuals, &ar_window, show_map, show_ar](const MapUpdate& u) {
      if (show_map) visuals.OnMapUpdate(u);
      if (show_ar) ar_window.Publish(u);
    };
  CollabHub hub(collab, &constrained);
  const StopArWindowOnExit stop_ar_window{&ar_window};
  if (options.ar_window) {
    ArWindowOptions a;
    a.title = "dslam enode " + std::to_string(options.node_id) + " AR";
    a.node_id = collab.node_id;
    a.camera = slam_camera;
    a.latest_frame = ArFrameSource(&recorder);
    a.edit = [&hub](ArEdit edit, ArEditReply reply) { hub.OnArEdit(std::move(edit), std::move(reply)); };
    if (const common::Status s = ar_window.Start(std::move(a)); !s.ok()) {
      DSLAM_LOG(ERROR, "app") << s.message();
      return kExitError;
    }
  }

  const common::FeatureExtractionOptions feature_options = FeatureOptions(options);
  ConstraintSearchOptions search_options;
  search_options.database.type = feature_options.type;
  search_options.relocaliser.features.type = feature_options.type;
  if (const common::Status s = search_options.Check(); !s.ok()) {
    DSLAM_LOG(ERROR, "app") << s.message();
    return kExitError;
  }
  MapIndex map_index(search_options);

  InputStage input(std::move(source.reader), *camera, input_options, &frames, record.get());
  TrackingStage tracking(slam_camera, tracking_options, &frames, &mapping_in, &updates, &recorder,
                         options.relocalise ? &map_index : nullptr);
  MappingStage mapping(slam_camera, mapping_options, &mapping_in, &updates, &keyframes);
  const bool index_keyframes = options.constraints || options.relocalise;
  ConstraintSearchStage constraints(feature_options, index_keyframes ? &map_index : nullptr,
                                    options.constraints, options.window_constraints, &keyframes,
                                    &constrained);
  OptimisationStage::Sinks to_hub;
  to_hub.on_keyframe = [&hub, &visuals](std::shared_ptr<const common::Keyframe> kf) {
    visuals.OnOwnKeyframe(kf);
    hub.OnOwnKeyframe(std::move(kf));
  };
  to_hub.on_optimised = [&hub](std::shared_ptr<const common::PoseGraph> g) { hub.OnOwnGraph(std::move(g)); };
  to_hub.on_peer_poses = [&hub](std::vector<common::PoseGraphVertex> v) { hub.OnPeerPoses(std::move(v)); };
  OptimisationStage optimisation(mapping_options.node_id, PoseGraphOptimiserOptions(), &constrained,
                                 &recorder, std::move(to_hub));

  common::Result<std::unique_ptr<common::MapJournal>> started_journal = StartJournal(options, loaded);
  if (!started_journal.ok()) {
    DSLAM_LOG(ERROR, "app") << started_journal.message();
    return kExitError;
  }
  std::unique_ptr<common::MapJournal> journal = std::move(started_journal).value();
  if (journal) optimisation.SetJournal(journal.get());

  const int loaded_keyframes = loaded ? static_cast<int>(loaded->keyframes.size()) : 0;
  if (loaded)
    RestoreLoadedMap(std::move(*loaded), options.load_map,
                     {mapping_options.node_id, mapping_options.first_local_id},
                     {&map_index, &recorder, &visuals, &hub, &optimisation});

  // Started once the loaded map is queued to it: a merge the mnode sends at once (to a node
  // that restarted) then sees that map, and so does the peer it is sent to.
  if (const common::Status s = hub.Start(); !s.ok()) {
    DSLAM_LOG(ERROR, "app") << "cannot start the network side: " << s.message();
    return kExitError;
  }

  const auto t0 = std::chrono::steady_clock::now();
  // SIGINT / SIGTERM (handlers installed by main): the input stops, the pipeline drains, the
  // outputs and the map are written and the mnode is told, as at the end of a replay.
  const StopListener stop_listener([&input, &hub](int signal) {
    DSLAM_LOG(WARNING, "app") << (signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "signal")
                              << ": stopping the input; finishing the map and "
                              << "writing the outputs (a second signal ends the process at once)";
    input.RequestStop();
    hub.EndLinger();
  });
  std::unique_ptr<StatusLine> status_line;
  if (live)
    status_line = std::make_unique<StatusLine>(
        [&input, &recorder, &hub, &record, missed = source.live] {
          const RunCounts run = recorder.Counts();
          LiveCounts c;
          c.delivered = input.delivered();
          c.dropped = input.dropped();
          c.missed = missed->missed();
          c.tracked = run.frames;
          c.keyframes = run.keyframes;
          c.lost = run.tracking_lost;
          c.merges = hub.merges();
          c.not_recorded = record ? record->not_recorded() : 0;
          return c;
        },
        std::chrono::seconds(1));
  common::Status input_status;
  std::thread input_thread([&] { input_status = input.Run(); });
  std::thread tracking_thread([&] {
    tracking.Run();
    frames.Close();  // stops the input thread too if tracking ended first
  });
  std::thread mapping_thread([&] {
    mapping.Run();
    updates.Close();
  });
  std::thread constraint_thread([&] { constraints.Run(); });
  std::thread optimisation_thread([&] { optimisation.Run(); });
  input_thread.join();
  std::string input_end = input.stop_requested() ? "signal" : "end";
  if (live && !input_status.ok()) {
    // Kept rather than waited for: a node that silently waits looks hung (docs/enode.md).
    DSLAM_LOG(WARNING, "app") << "camera " << source.name << " went away: " << input_status.message()
                              << "; keeping the map and writing the outputs";
    input_end = "camera gone";
  }
  common::Status record_status;
  if (record) record_status = record->Finish();
  tracking_thread.join();
  mapping_thread.join();
  constraint_thread.join();
  if (status_line) status_line->Stop();
  if (options.ar_window && !ar_window.closed() && !input.stop_requested()) {
    // Cubes placed now still reach the peers; the outputs are written once it is closed.
    DSLAM_LOG(INFO, "app") << "replay finished: the AR window stays open on the last frame until "
                              "you close it (q)";
    ar_window.WaitClosed();
  }
  hub.Linger();  // merges and loop closures still reach the optimisation thread
  constrained.Close();
  optimisation_thread.join();
  hub.Finish();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const RunSnapshot snapshot = recorder.Snapshot();
  RunSummary summary;
  summary.elapsed_s = elapsed + lens_s;
  summary.lens_calibration_s = lens_s;
  if (lens) {
    summary.lens_k1 = lens->k1;
    summary.lens_applied = lens->applied;
    summary.lens_message = lens->message;
  }
  summary.frames_delivered = input.delivered();
  summary.dropped_frames = input.dropped();
  summary.camera_missed = source.live ? source.live->missed() : 0;
  summary.recorded_frames = record ? record->recorded() : 0;
  summary.unrecorded_frames = record ? record->not_recorded() : 0;
  summary.input_end = input_end;
  summary.deterministic = deterministic;
  SummariseCollab(hub, elapsed, &summary);
  summary.constraints = constraints.constraints();
  summary.loop_closures = constraints.loop_closures();
  summary.write_keyframes = options.write_keyframes;
  summary.loaded_keyframes = loaded_keyframes;
  if (const common::Status s = WriteRunOutputs(snapshot, summary, options.out); !s.ok()) {
    DSLAM_LOG(ERROR, "app") << "cannot write outputs: " << s.message();
    return kExitError;
  }
  if (const common::Status s = WriteMergedKeyframes(snapshot, hub, options.out); !s.ok()) {
    DSLAM_LOG(ERROR, "app") << "cannot write outputs: " << s.message();
    return kExitError;
  }
  if (journal) {
    if (const common::Status s = SaveMapAndDropJournal(snapshot, optimisation.graph(), options, &journal); !s.ok()) {
      DSLAM_LOG(ERROR, "app") << "cannot save the map: " << s.message();
      return kExitError;
    }
  }
  const std::string ar_dir = !options.ar_out.empty() ? options.ar_out : (options.ar ? options.out + "/ar" : "");
  if (!ar_dir.empty()) {
    const common::Status s = WriteArFrames(
        snapshot, hub, {options.format, options.dataset, options.first, options.last}, *camera, ar_dir);
    if (!s.ok()) DSLAM_LOG(ERROR, "app") << "AR frames: " << s.message();
  }
  if (const common::Status s = visuals.Finish(hub.FinalMap()); !s.ok())
    DSLAM_LOG(ERROR, "app") << s.message();
  if (!input_status.ok() && !live) {
    DSLAM_LOG(ERROR, "app") << "reading the dataset failed: " << input_status.message();
    return kExitError;
  }
  if (!record_status.ok()) {
    DSLAM_LOG(ERROR, "app") << record_status.message();
    return kExitError;
  }
  LogRunEnd(snapshot, summary, options.out);
  if (!snapshot.initialised) {
    DSLAM_LOG(ERROR, "app") << "refusing to start: " << snapshot.init_message;
    return kExitNotInitialised;
  }
  return kExitOk;
}

}  // namespace dslam::enode
