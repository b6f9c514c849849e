// Everything an enode run shows of its map, behind one object the app wires in: keyframe
// dumps (--dump-keyframes DIR: one .dkf file per finished keyframe, common/wire/
// keyframe_file.h), map snapshots (--map-snapshots DIR: PNG views when a merge is ordered,
// when the peer's map has been joined, and at the end) and the live viewer (--viewer).
// Files are written on its own thread, fed by bounded queues: the pipeline threads only
// hand over shared keyframes and map updates.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <variant>

#include "common/concurrency/bounded_queue.h"
#include "common/core/status.h"
#include "enode/collab/map_update.h"
#include "enode/viewer/map_viewer.h"

namespace dslam::enode {

struct MapVisualsOptions {
  uint32_t node_id = 0;
  std::string dump_keyframes_dir;  // "" = off
  std::string snapshots_dir;       // "" = off
  bool viewer = false;
  bool wait_for_viewer = true;     // Finish() waits until the user closes the window
  std::function<std::optional<common::Sim3d>()> current_camera;  // for the viewer
};

class MapVisuals {
 public:
  MapVisuals() = default;
  ~MapVisuals();
  MapVisuals(const MapVisuals&) = delete;
  MapVisuals& operator=(const MapVisuals&) = delete;

  // Creates the folders, starts the writer thread and opens the viewer.
  common::Status Start(MapVisualsOptions options);
  bool active() const { return worker_.joinable() || viewer_ != nullptr; }

  // Optimisation thread: a keyframe entered the pose graph (dumped with its features).
  void OnOwnKeyframe(common::KeyframePtr keyframe);
  // Collaboration thread (CollabHubOptions::on_map_update).
  void OnMapUpdate(const MapUpdate& update);
  // After the run: the final snapshots; waits for the writer and (wait_for_viewer) for the
  // window to be closed. Returns the first write error.
  common::Status Finish(const MapUpdate& final_map);

  // Snapshot files written so far (for the run's summary).
  std::vector<std::string> snapshot_files() const;
  MapViewer* viewer() { return viewer_.get(); }

 private:
  struct Snapshot {
    std::string name;
    MapUpdate map;
  };
  using Job = std::variant<common::KeyframePtr, Snapshot>;
  void Run();

  MapVisualsOptions options_;
  common::BoundedQueue<Job> jobs_{256};
  std::thread worker_;
  std::unique_ptr<MapViewer> viewer_;
  mutable std::mutex mutex_;
  common::Status error_;                 // guarded by mutex_: first write error
  std::vector<std::string> snapshots_;   // guarded by mutex_
  int keyframes_dumped_ = 0;             // worker thread
};

}  // namespace dslam::enode
