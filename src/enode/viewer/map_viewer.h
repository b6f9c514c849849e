// enode --viewer: a live 3D window (OpenCV viz) on the map. Its own thread owns the window;
// the pipeline only hands it MapUpdates (Publish: swaps a pointer, never blocks) and the
// viewer polls them and the current camera between redraws, so tracking is never stalled.
// Shows the semi-dense points and keyframe frustums coloured by owner (map_scene.h palette),
// the current camera (white) and, on a key, the pose-graph edges. Keys (besides viz's own:
// mouse to orbit/zoom/pan, r reset, j screenshot, e/q quit): g edges, k keyframes,
// m points, o peers' maps.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "enode/collab/map_update.h"

namespace dslam::enode {

struct MapViewerOptions {
  std::string title = "dslam map";
  cv::Size size{1280, 800};
  // Polled every redraw (e.g. RunRecorder::CurrentCamera); may be empty.
  std::function<std::optional<common::Sim3d>()> current_camera;
  bool show_edges = false;
};

// False when this build has no OpenCV viz (the window then cannot open).
bool MapViewerAvailable();

class MapViewer {
 public:
  MapViewer() = default;
  ~MapViewer() { Stop(); }
  MapViewer(const MapViewer&) = delete;
  MapViewer& operator=(const MapViewer&) = delete;

  // Opens the window on the viewer thread; fails without viz or an X display.
  common::Status Start(MapViewerOptions options);
  // Any thread, cheap: the next redraw shows this map.
  void Publish(MapUpdate update);
  // The window as drawn once everything published so far is shown (viewer thread renders it).
  common::Result<cv::Mat> Screenshot();
  // Blocks until the user closes the window (or Stop).
  void WaitClosed();
  bool closed() const { return closed_.load(); }
  void Stop();

 private:
  void Run(std::promise<common::Status>* started);

  MapViewerOptions options_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> closed_{true};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::shared_ptr<const MapUpdate> latest_;  // guarded by mutex_
  uint64_t published_ = 0;                   // guarded by mutex_
  uint64_t drawn_ = 0;                       // guarded by mutex_
  int screenshot_requests_ = 0;              // guarded by mutex_
  std::optional<cv::Mat> screenshot_;        // guarded by mutex_
};

}  // namespace dslam::enode
