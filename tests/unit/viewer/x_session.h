// Test helper: an X client beside the window under test. It finds a top-level window by its
// title, reads back what the X server shows in it, and injects real mouse clicks and key
// presses through the XTest extension (libxtst). Xlib stays in x_session.cc: its macros
// (Status, None, ...) must not meet the project's headers.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace dslam::testing {

class XSession {
 public:
  // Null, with the reason in *why, without a display or the XTest extension.
  static std::unique_ptr<XSession> Open(std::string* why);
  ~XSession();
  XSession(const XSession&) = delete;
  XSession& operator=(const XSession&) = delete;

  // Waits up to timeout_s for a window titled `title`; remembers where it is on the screen.
  bool FindWindow(const std::string& title, double timeout_s);
  // What the screen shows in the window's top-left width x height pixels (BGR).
  cv::Mat Grab(int width, int height) const;
  // A left click at window coordinates (x, y): pointer motion, press, release.
  void Click(int x, int y) const;
  // A key by its X keysym name ("d", "plus", "Delete", "Escape"), with shift when the
  // keysym needs it.
  bool Key(const std::string& keysym) const;

 private:
  XSession() = default;
  void* display_ = nullptr;   // Display*
  unsigned long window_ = 0;  // Window
  int origin_x_ = 0, origin_y_ = 0;
};

}  // namespace dslam::testing
