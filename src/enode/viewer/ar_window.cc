#include "enode/viewer/ar_window.h"

#include <opencv2/highgui.hpp>

#include "common/core/logging.h"
#include "enode/viewer/x11_display.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "ar-window";

std::string Describe(ArEdit::Kind kind, const ArEditResult& r) {
  if (!r.status.ok()) return "no change: " + r.status.message();
  if (!r.object) return "done";
  const std::string name = "cube " + ObjectName(r.object->id);
  switch (kind) {
    case ArEdit::Kind::kPlace:
      return name + " placed on keyframe " + r.object->anchor.ToString();
    case ArEdit::Kind::kRemove:
      return name + " removed";
    case ArEdit::Kind::kResize:
      return name + " resized";
  }
  return "done";
}
}  // namespace

bool ArWindowAvailable() {
  // highgui built without a GUI says "GUI: NONE".
  const std::string info = cv::getBuildInformation();
  const size_t gui = info.find("GUI:");
  if (gui == std::string::npos) return false;
  const size_t value = info.find_first_not_of(" \t", gui + 4);
  return value != std::string::npos && info.compare(value, 4, "NONE") != 0;
}

common::Status ArWindow::Start(ArWindowOptions options) {
  CHECK(!thread_.joinable()) << "ArWindow started twice";
  if (!ArWindowAvailable())
    return common::Status::Error("--ar-window: this build's OpenCV has no highgui window support");
  auto display = std::make_unique<XDisplayHold>();
  if (!display->problem().empty())
    return common::Status::Error("--ar-window needs an X display (" + display->problem() +
                                 "; headless: use --ar-out DIR, or run under xvfb-run)");
  if (options.camera.width <= 0 || options.camera.height <= 0)
    return common::Status::Error("--ar-window: no camera size");
  options_ = std::move(options);
  stop_ = false;
  std::promise<common::Status> started;
  auto result = started.get_future();
  thread_ = std::thread([this, &started] { Run(&started); });
  const common::Status s = result.get();
  if (!s.ok()) {
    thread_.join();
    return s;
  }
  display_ = std::move(display);
  return s;
}

void ArWindow::OnMouse(int event, int x, int y, int /*flags*/, void* self) {
  if (event == cv::EVENT_LBUTTONDOWN) static_cast<ArWindow*>(self)->clicks_.push_back({x, y});
}

std::string ArWindow::Send(const ArRequest& request, const std::optional<ArLiveFrame>& frame) {
  if (!options_.edit) return "no collaboration thread to send the request to";
  ArEdit edit;
  std::string pending;
  if (const auto* place = std::get_if<ArPlaceRequest>(&request)) {
    if (!frame || !frame->points_in_kf) return "no tracked frame to place a cube on yet";
    edit.kind = ArEdit::Kind::kPlace;
    edit.surface.keyframe = frame->keyframe;
    edit.surface.points_in_kf = frame->points_in_kf;
    edit.surface.cam_from_kf = common::Sim3d(frame->frame_from_kf);
    edit.surface.camera = options_.camera;
    edit.pixel = place->pixel;
    pending = "placing a cube at (" + std::to_string(static_cast<int>(place->pixel.x())) + ", " +
              std::to_string(static_cast<int>(place->pixel.y())) + ")";
  } else if (const auto* remove = std::get_if<ArRemoveRequest>(&request)) {
    edit.kind = ArEdit::Kind::kRemove;
    edit.object = remove->object;
    pending = "removing cube " + ObjectName(remove->object);
  } else {
    const auto& resize = std::get<ArResizeRequest>(request);
    edit.kind = ArEdit::Kind::kResize;
    edit.object = resize.object;
    edit.factor = resize.factor;
    pending = "resizing cube " + ObjectName(resize.object);
  }
  const ArEdit::Kind kind = edit.kind;
  options_.edit(std::move(edit), [replies = replies_, kind](const ArEditResult& r) {
    std::lock_guard<std::mutex> lock(replies->mutex);
    replies->items.emplace_back(kind, r);
  });
  return pending;
}

void ArWindow::Run(std::promise<common::Status>* started) {
  const std::string& title = options_.title;
  try {
    cv::namedWindow(title, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    cv::setMouseCallback(title, &ArWindow::OnMouse, this);
  } catch (const cv::Exception& e) {
    started->set_value(
        common::Status::Error(std::string("--ar-window: cannot open the window: ") + e.what()));
    return;
  }
  closed_ = false;
  started->set_value(common::Status::Ok());  // `started` is gone after this
  DSLAM_LOG(INFO, kModule) << "AR window open: " << ArInteraction::HelpLine();

  ArInteraction interaction(options_.node_id);
  ArView view(options_.camera, options_.node_id);
  std::optional<ArLiveFrame> frame;
  uint64_t map_version = 0;
  std::string message = "click on a mapped surface to place a cube";
  bool dirty = true;
  std::vector<ArObjectOnScreen> own_on_screen;  // in the picture shown last
  try {
    while (!stop_ && !interaction.close_requested()) {
      // Replies before the map: the hub tells the observers before it replies, so the update
      // with a placed cube is here when its reply is.
      std::vector<std::pair<ArEdit::Kind, ArEditResult>> replies;
      {
        std::lock_guard<std::mutex> lock(replies_->mutex);
        replies.swap(replies_->items);
      }
      std::shared_ptr<const MapUpdate> latest;
      uint64_t version = 0, serving = 0;
      bool want_shown = false;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        latest = latest_;
        version = published_;
        serving = shown_requested_;
        want_shown = shown_requested_ > shown_served_;
      }
      if (version != map_version) {
        view.SetMap(latest);
        if (latest) interaction.OnObjects(latest->objects);
        map_version = version;
        dirty = true;
      }
      for (const auto& [kind, r] : replies) {
        if (kind == ArEdit::Kind::kPlace && r.status.ok() && r.object)
          interaction.OnPlaced(r.object->id);
        message = Describe(kind, r);
        dirty = true;
      }
      if (options_.latest_frame) {
        if (std::optional<ArLiveFrame> f = options_.latest_frame()) {
          if (!frame || f->index != frame->index || f->keyframe != frame->keyframe ||
              f->points_in_kf != frame->points_in_kf)
            dirty = true;
          frame = std::move(f);
        }
      }
      const bool draw = dirty || want_shown;
      ArShown shown;
      if (draw) {
        ArOverlay overlay;
        overlay.show_points = interaction.show_points();
        overlay.selected = interaction.selected();
        int own = 0, peers = 0;
        if (latest)
          for (const common::VirtualObject& o : latest->objects)
            if (!o.removed) ++(o.owner == options_.node_id ? own : peers);
        overlay.status = "node " + std::to_string(options_.node_id) +
                         (frame ? " | frame " + std::to_string(frame->index) + " on keyframe " +
                                      frame->keyframe.ToString()
                                : "") +
                         " | cubes: " + std::to_string(own) + " own, " + std::to_string(peers) +
                         " peers'" +
                         (overlay.selected ? " | selected " + ObjectName(*overlay.selected) : "") +
                         " | " + message;
        shown.picture = frame ? view.Draw(*frame, overlay)
                              : view.DrawWaiting("waiting for the first tracked frame", overlay);
        shown.frame_index = frame ? frame->index : -1;
        shown.selected = overlay.selected;
        shown.show_points = overlay.show_points;
        shown.status = overlay.status;
        cv::imshow(title, shown.picture.bgr);
        own_on_screen.clear();
        for (const ArObjectOnScreen& o : shown.picture.objects)
          if (o.owner == options_.node_id) own_on_screen.push_back(o);
        dirty = false;
      }
      const int key = cv::waitKeyEx(options_.redraw_ms);
      if (draw) {
        std::lock_guard<std::mutex> lock(mutex_);
        shown_ = shown;
        shown_served_ = std::max(shown_served_, serving);
      }
      cv_.notify_all();
      // Input on the picture just shown.
      for (const Click& c : clicks_) {
        if (c.y >= options_.camera.height || c.x >= options_.camera.width) continue;  // text strip
        if (auto request = interaction.OnClick(Eigen::Vector2d(c.x, c.y), own_on_screen))
          message = Send(*request, frame);
        dirty = true;
      }
      clicks_.clear();
      if (key != -1) {
        if (auto request = interaction.OnKey(key)) message = Send(*request, frame);
        dirty = true;
      }
    }
    cv::destroyWindow(title);
    cv::waitKey(1);
  } catch (const cv::Exception& e) {
    DSLAM_LOG(ERROR, kModule) << "AR window failed: " << e.what();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
  DSLAM_LOG(INFO, kModule) << "AR window closed (SLAM carries on)";
}

void ArWindow::Publish(MapUpdate update) {
  auto shared = std::make_shared<const MapUpdate>(std::move(update));
  std::lock_guard<std::mutex> lock(mutex_);
  latest_ = std::move(shared);
  ++published_;
}

common::Result<ArShown> ArWindow::NextShown(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (closed_) return common::Status::Error("the AR window is not open");
  const uint64_t mine = ++shown_requested_;
  const bool got =
      cv_.wait_for(lock, timeout, [&] { return shown_served_ >= mine || closed_.load(); });
  if (!got || shown_served_ < mine || !shown_)
    return common::Status::Error(closed_ ? "the AR window was closed"
                                         : "the AR window did not draw in time");
  return *shown_;
}

void ArWindow::WaitClosed() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return closed_.load() || !thread_.joinable(); });
}

void ArWindow::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  display_.reset();
}

}  // namespace dslam::enode
