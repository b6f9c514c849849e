#include "enode/viewer/map_viewer.h"

#include <cstdlib>

#include "common/core/logging.h"
#include "enode/viewer/map_scene.h"
#include "enode/viewer/map_snapshot.h"

#ifdef DSLAM_HAVE_VIZ
#include <opencv2/viz.hpp>
#endif
#include "enode/viewer/x11_display.h"
#include "enode/viewer/x11_errors.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "viewer";
}

#ifndef DSLAM_HAVE_VIZ
bool MapViewerAvailable() { return false; }
common::Status MapViewer::Start(MapViewerOptions) {
  return common::Status::Error("--viewer: this enode was built without OpenCV viz "
                               "(install libopencv-viz-dev and rebuild)");
}
void MapViewer::Run(std::promise<common::Status>*) {}
#else
bool MapViewerAvailable() { return true; }

namespace {


cv::viz::Color VizColour(const cv::Scalar& bgr) { return cv::viz::Color(bgr[0], bgr[1], bgr[2]); }

cv::Affine3d Pose(const common::Sim3d& map_from_cam) {
  const Eigen::Matrix3d r = map_from_cam.rotation.toRotationMatrix();
  cv::Matx33d rm;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rm(i, j) = r(i, j);
  const Eigen::Vector3d& t = map_from_cam.translation;
  return cv::Affine3d(rm, cv::Vec3d(t.x(), t.y(), t.z()));
}

cv::Matx33d Intrinsics(const common::PinholeCamera& c) {
  if (c.fx <= 0) return cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1);
  return cv::Matx33d(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

struct Layers {
  bool edges = false, keyframes = true, points = true, peers = true;
};

// What the window shows now; rebuilt from a scene.
class SceneWidgets {
 public:
  explicit SceneWidgets(cv::viz::Viz3d* window) : window_(window) {}

  void Show(const MapScene& scene, const Layers& layers) {
    for (const std::string& id : ids_) window_->removeWidget(id);
    ids_.clear();
    const double radius = PerspectiveViewPoint(scene).radius;
    std::vector<cv::Vec3f> pts;
    std::vector<cv::Vec3b> colours;
    if (layers.points) {
      for (size_t i = 0; i < scene.points.size(); ++i) {
        if (!layers.peers && scene.point_slot[i] != 0) continue;
        const auto& p = scene.points[i];
        pts.emplace_back(p.x(), p.y(), p.z());
        const cv::Scalar c = OwnerPalette(scene.point_slot[i]).points;
        colours.emplace_back(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                             static_cast<uint8_t>(c[2]));
      }
    }
    if (!pts.empty()) {
      cv::viz::WCloud cloud(cv::Mat(pts, true).reshape(3, 1), cv::Mat(colours, true).reshape(3, 1));
      cloud.setRenderingProperty(cv::viz::POINT_SIZE, 2.0);
      Add("points", cloud);
    }
    if (layers.keyframes) {
      int i = 0;
      for (const SceneKeyframe& k : scene.keyframes) {
        if (!layers.peers && k.owner != scene.own_node) continue;
        cv::viz::WCameraPosition frustum(Intrinsics(k.camera), 0.06 * radius,
                                         VizColour(OwnerPalette(scene.Slot(k.owner)).frustum));
        Add("kf" + std::to_string(i++), frustum, Pose(k.map_from_kf));
      }
    }
    if (layers.edges) {
      int i = 0;
      for (const auto& [a, b] : scene.edges) {
        if (i >= 3000) break;
        Add("edge" + std::to_string(i++),
            cv::viz::WLine(cv::Point3d(a.x(), a.y(), a.z()), cv::Point3d(b.x(), b.y(), b.z()),
                           cv::viz::Color(160, 160, 160)));
      }
    }
    std::string legend = "node " + std::to_string(scene.own_node) + " map";
    for (size_t s = 0; s < scene.owners.size(); ++s) {
      const uint32_t owner = scene.owners[s];
      const auto kf = scene.keyframes_per_owner.find(owner);
      legend += "\n" + std::string(s == 0 ? "own  " : "peer ") + std::to_string(owner) + ": " +
                std::to_string(kf == scene.keyframes_per_owner.end() ? 0 : kf->second) +
                " keyframes (" + (s == 0 ? "blue" : s == 1 ? "orange" : s == 2 ? "green" : "other") +
                ")";
    }
    legend += "\nkeys: g edges " + std::string(layers.edges ? "on" : "off") + ", k keyframes, m points, o peers";
    Add("legend", cv::viz::WText(legend, cv::Point(10, 10), 14, cv::viz::Color::white()));
  }

 private:
  template <typename W>
  void Add(const std::string& id, const W& widget, const cv::Affine3d& pose = cv::Affine3d::Identity()) {
    window_->showWidget(id, widget, pose);
    ids_.push_back(id);
  }
  cv::viz::Viz3d* window_;
  std::vector<std::string> ids_;
};

struct KeyState {
  Layers* layers;
  bool* dirty;
};

void OnKey(const cv::viz::KeyboardEvent& event, void* cookie) {
  if (event.action != cv::viz::KeyboardEvent::KEY_DOWN) return;
  auto* state = static_cast<KeyState*>(cookie);
  bool* flag = nullptr;
  switch (event.code) {
    case 'g': flag = &state->layers->edges; break;
    case 'k': flag = &state->layers->keyframes; break;
    case 'm': flag = &state->layers->points; break;
    case 'o': flag = &state->layers->peers; break;
    default: return;
  }
  *flag = !*flag;
  *state->dirty = true;
}

}  // namespace

void MapViewer::Run(std::promise<common::Status>* started) {
  InstallXErrorHandler();
  // viz (VTK 9.1) closes its first X connection while it builds the window and opens
  // another right after; were that the only client, Xvfb would reset in between and VTK
  // crash on the null display. This connection outlives the window (declared first).
  const XDisplayHold hold;
  if (!hold.problem().empty()) {
    started->set_value(common::Status::Error("map viewer: " + hold.problem()));
    return;
  }
  cv::viz::Viz3d window(options_.title);
  window.setWindowSize(options_.size);
  window.setBackgroundColor(cv::viz::Color(28, 28, 28), cv::viz::Color(50, 50, 50));
  Layers layers;
  layers.edges = options_.show_edges;
  bool dirty = false;
  KeyState keys{&layers, &dirty};
  window.registerKeyboardCallback(&OnKey, &keys);
  window.spinOnce(1, true);
  closed_ = false;
  started->set_value(common::Status::Ok());
  DSLAM_LOG(INFO, kModule) << "map viewer open: mouse to orbit/zoom, keys g (pose-graph edges), "
                              "k (keyframes), m (points), o (peers' maps), q to close";
  SceneBuilder builder;
  SceneWidgets widgets(&window);
  std::shared_ptr<const MapUpdate> shown;
  uint64_t shown_version = 0;
  size_t placed_owners = 0;  // the view is placed again when a merge brings another map
  std::optional<common::Sim3d> camera_shown;
  double scene_radius = 1.0;
  auto last_build = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  while (!stop_ && !window.wasStopped()) {
    std::shared_ptr<const MapUpdate> latest;
    uint64_t version = 0;
    bool want_shot = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest = latest_;
      version = published_;
      want_shot = screenshot_requests_ > 0;
    }
    const auto now = std::chrono::steady_clock::now();
    // Rebuilt at most 4 times a second (a key press or a screenshot request at once).
    if (latest && (version != shown_version || dirty) &&
        (dirty || want_shot || now - last_build > std::chrono::milliseconds(250))) {
      const MapScene scene = builder.Build(*latest, std::nullopt);
      widgets.Show(scene, layers);
      scene_radius = PerspectiveViewPoint(scene).radius;
      if (scene.owners.size() > placed_owners && !scene.points.empty()) {
        const ViewPoint v = PerspectiveViewPoint(scene);
        window.setViewerPose(cv::viz::makeCameraPose(cv::Vec3d(v.eye.x(), v.eye.y(), v.eye.z()),
                                                     cv::Vec3d(v.focus.x(), v.focus.y(), v.focus.z()),
                                                     cv::Vec3d(v.up.x(), v.up.y(), v.up.z())));
        placed_owners = scene.owners.size();
      }
      shown = latest;
      shown_version = version;
      dirty = false;
      last_build = now;
    }
    if (options_.current_camera && shown && !shown->keyframes.empty()) {
      const auto camera = options_.current_camera();
      if (camera && (!camera_shown || camera->translation != camera_shown->translation)) {
        if (!camera_shown) {
          window.showWidget("camera", cv::viz::WCameraPosition(
                                          Intrinsics(shown->keyframes.back().keyframe->camera),
                                          0.1 * scene_radius, cv::viz::Color::white()));
        }
        window.setWidgetPose("camera", Pose(common::Sim3d(camera->rotation, camera->translation, 1.0)));
        camera_shown = camera;
      }
    }
    window.spinOnce(30, true);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      drawn_ = shown_version;
      if (screenshot_requests_ > 0 && drawn_ == published_) {
        screenshot_ = window.getScreenshot().clone();
        screenshot_requests_ = 0;
      }
    }
    cv_.notify_all();
  }
  window.close();
  closed_ = true;
  cv_.notify_all();
  DSLAM_LOG(INFO, kModule) << "map viewer closed";
}
#endif  // DSLAM_HAVE_VIZ

#ifdef DSLAM_HAVE_VIZ
common::Status MapViewer::Start(MapViewerOptions options) {
  CHECK(!thread_.joinable()) << "MapViewer started twice";
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
    return common::Status::Error("--viewer needs an X display (DISPLAY is not set; headless: "
                                 "use --map-snapshots DIR, or run under xvfb-run)");
  options_ = std::move(options);
  stop_ = false;
  std::promise<common::Status> started;
  auto result = started.get_future();
  thread_ = std::thread([this, &started] { Run(&started); });
  return result.get();
}
#endif

void MapViewer::Publish(MapUpdate update) {
  auto shared = std::make_shared<const MapUpdate>(std::move(update));
  std::lock_guard<std::mutex> lock(mutex_);
  latest_ = std::move(shared);
  ++published_;
}

common::Result<cv::Mat> MapViewer::Screenshot() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (closed_) return common::Status::Error("the map viewer is not open");
  screenshot_.reset();
  ++screenshot_requests_;
  const bool got = cv_.wait_for(lock, std::chrono::seconds(20),
                                [this] { return screenshot_.has_value() || closed_.load(); });
  if (!got || !screenshot_) return common::Status::Error("the map viewer did not draw in time");
  cv::Mat shot = *screenshot_;
  screenshot_.reset();
  return shot;
}

void MapViewer::WaitClosed() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return closed_.load() || !thread_.joinable(); });
}

void MapViewer::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace dslam::enode
