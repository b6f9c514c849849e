#include "enode/viewer/map_visuals.h"

#include <filesystem>

#include "common/core/logging.h"
#include "common/wire/keyframe_file.h"
#include "enode/viewer/map_scene.h"
#include "enode/viewer/map_snapshot.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "visuals";

common::Status MakeDir(const std::string& dir, const std::string& flag) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    return common::Status::Error(flag + " " + dir + ": cannot create the folder" +
                                 (ec ? ": " + ec.message() : ""));
  return common::Status::Ok();
}
}  // namespace

MapVisuals::~MapVisuals() {
  jobs_.Close();
  if (worker_.joinable()) worker_.join();
  if (viewer_) viewer_->Stop();
}

common::Status MapVisuals::Start(MapVisualsOptions options) {
  options_ = std::move(options);
  if (!options_.dump_keyframes_dir.empty())
    DSLAM_RETURN_IF_ERROR(MakeDir(options_.dump_keyframes_dir, "--dump-keyframes"));
  if (!options_.snapshots_dir.empty())
    DSLAM_RETURN_IF_ERROR(MakeDir(options_.snapshots_dir, "--map-snapshots"));
  if (options_.viewer) {
    viewer_ = std::make_unique<MapViewer>();
    MapViewerOptions v;
    v.title = "dslam enode " + std::to_string(options_.node_id) + " map";
    v.current_camera = options_.current_camera;
    const common::Status opened = viewer_->Start(v);
    if (!opened.ok()) {
      viewer_.reset();
      return opened;
    }
  }
  if (!options_.dump_keyframes_dir.empty() || !options_.snapshots_dir.empty())
    worker_ = std::thread([this] { Run(); });
  return common::Status::Ok();
}

void MapVisuals::OnOwnKeyframe(common::KeyframePtr keyframe) {
  if (!options_.dump_keyframes_dir.empty() && keyframe) jobs_.Push(std::move(keyframe));
}

void MapVisuals::OnMapUpdate(const MapUpdate& update) {
  if (viewer_) viewer_->Publish(update);
  if (options_.snapshots_dir.empty()) return;
  // Before: the map as it is when the mnode orders the merge; after: once the peer's map is
  // joined (and the joined graph optimised).
  if (update.reason == MapUpdate::Reason::kMergeCommand)
    jobs_.Push(Snapshot{"merge" + std::to_string(update.merges) + "_before", update});
  else if (update.reason == MapUpdate::Reason::kPeerMap)
    jobs_.Push(Snapshot{"merge" + std::to_string(update.peer_maps) + "_after", update});
}

common::Status MapVisuals::Finish(const MapUpdate& final_map) {
  if (viewer_) viewer_->Publish(final_map);
  if (!options_.snapshots_dir.empty()) jobs_.Push(Snapshot{"final", final_map});
  jobs_.Close();
  if (worker_.joinable()) worker_.join();
  if (viewer_) {
    if (options_.wait_for_viewer && !viewer_->closed()) {
      DSLAM_LOG(INFO, kModule) << "run finished: the map viewer stays open until you close it (q)";
      viewer_->WaitClosed();
    }
    viewer_->Stop();
  }
  if (keyframes_dumped_ > 0)
    DSLAM_LOG(INFO, kModule) << keyframes_dumped_ << " keyframes dumped to " << options_.dump_keyframes_dir;
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

std::vector<std::string> MapVisuals::snapshot_files() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshots_;
}

void MapVisuals::Run() {
  SceneBuilder builder;
  while (auto job = jobs_.Pop()) {
    common::Status status;
    if (auto* kf = std::get_if<common::KeyframePtr>(&*job)) {
      const std::string path = options_.dump_keyframes_dir + "/" + common::KeyframeFileName((*kf)->id);
      status = common::WriteKeyframeFile(**kf, path).WithContext("--dump-keyframes");
      if (status.ok()) ++keyframes_dumped_;
    } else {
      const Snapshot& s = std::get<Snapshot>(*job);
      const MapScene scene = builder.Build(s.map, std::nullopt);
      SnapshotOptions o;
      o.title = "node " + std::to_string(s.map.node) + ", " + s.name;
      status = WriteMapSnapshots(scene, options_.snapshots_dir, s.name, o).WithContext("--map-snapshots");
      if (status.ok()) {
        std::lock_guard<std::mutex> lock(mutex_);
        snapshots_.push_back(options_.snapshots_dir + "/" + s.name + "_top.png");
        snapshots_.push_back(options_.snapshots_dir + "/" + s.name + "_perspective.png");
        DSLAM_LOG(INFO, kModule) << "map snapshot " << s.name << ": " << scene.keyframes.size()
                                 << " keyframes, " << scene.points.size() << " points ("
                                 << scene.owners.size() << " maps) in " << options_.snapshots_dir;
      }
    }
    if (!status.ok()) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (error_.ok()) {
        DSLAM_LOG(ERROR, kModule) << status.message();
        error_ = status;
      }
    }
  }
}

}  // namespace dslam::enode
