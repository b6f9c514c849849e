// enode --ar-window: the AR view in an OpenCV highgui window on its own thread. Every redraw
// it polls the latest tracked frame (never waiting for tracking) and draws it with its
// keyframe's semi-dense points and every virtual object (ar_view.h); the collaboration
// thread hands it map updates (Publish swaps a pointer, never blocks). Mouse and keys go
// through ArInteraction (enode/ar/ar_interaction.h); what they ask for goes to the
// collaboration thread as ArEdits (CollabHub::OnArEdit), which places the cube exactly as a
// scripted one: same placement, a globally unique id and owner, sent to merged peers.
// Closing the window (q, Esc) only closes the window: SLAM carries on.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/core/status.h"
#include "enode/ar/ar_edit.h"
#include "enode/collab/map_update.h"
#include "enode/viewer/ar_view.h"
#include "enode/viewer/x11_display.h"

namespace dslam::enode {

struct ArWindowOptions {
  std::string title = "dslam AR";
  uint32_t node_id = 0;
  common::PinholeCamera camera;  // of the frames (undistorted)
  // Polled every redraw, on the window thread; may be empty.
  std::function<std::optional<ArLiveFrame>()> latest_frame;
  // Where place / remove / resize requests go (CollabHub::OnArEdit); must not block.
  std::function<void(ArEdit, ArEditReply)> edit;
  int redraw_ms = 30;
};

// What the window showed: the image given to highgui and what was drawn in it.
struct ArShown {
  ArPicture picture;
  int frame_index = -1;  // -1: no tracked frame yet
  std::optional<uint64_t> selected;
  bool show_points = true;
  std::string status;
};

// False when this build's OpenCV has no highgui window support.
bool ArWindowAvailable();

class ArWindow {
 public:
  ArWindow() = default;
  ~ArWindow() { Stop(); }
  ArWindow(const ArWindow&) = delete;
  ArWindow& operator=(const ArWindow&) = delete;

  // Opens the window on its thread; fails (never crashes) without an X display.
  common::Status Start(ArWindowOptions options);
  // Any thread, cheap: objects and keyframe poses for the next redraws.
  void Publish(MapUpdate update);
  // A picture drawn after this call, once highgui has had it on screen for one redraw
  // period (the window redraws for it).
  common::Result<ArShown> NextShown(std::chrono::milliseconds timeout = std::chrono::seconds(10));
  // Blocks until the user closes the window (or Stop).
  void WaitClosed();
  bool closed() const { return closed_.load(); }
  void Stop();

 private:
  struct Click {
    int x = 0, y = 0;
  };
  // The hub's answers; shared with the reply callbacks, which may outlive the window.
  struct Replies {
    std::mutex mutex;
    std::vector<std::pair<ArEdit::Kind, ArEditResult>> items;  // guarded by mutex
  };
  static void OnMouse(int event, int x, int y, int flags, void* self);
  void Run(std::promise<common::Status>* started);
  // Window thread: hands a request to the hub; returns the status line to show.
  std::string Send(const ArRequest& request, const std::optional<ArLiveFrame>& frame);

  ArWindowOptions options_;
  std::unique_ptr<XDisplayHold> display_;  // while the window is open (see x11_display.h)
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> closed_{true};
  std::vector<Click> clicks_;  // window thread only (highgui calls OnMouse inside waitKey)
  std::shared_ptr<Replies> replies_ = std::make_shared<Replies>();
  std::mutex mutex_;
  std::condition_variable cv_;
  std::shared_ptr<const MapUpdate> latest_;  // guarded by mutex_
  uint64_t published_ = 0;                   // guarded by mutex_
  uint64_t shown_requested_ = 0;             // guarded by mutex_: NextShown calls so far
  uint64_t shown_served_ = 0;                // guarded by mutex_: requests drawn for
  std::optional<ArShown> shown_;             // guarded by mutex_: the latest picture
};

}  // namespace dslam::enode
