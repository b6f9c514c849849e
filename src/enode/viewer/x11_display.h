// A connection to the X display, opened before a window toolkit tries: OpenCV's Qt backend
// aborts the process when it cannot connect, so the window first asks here. Held for the
// window's life, it also keeps the X server from resetting between this check and the
// toolkit's own connection (Xvfb resets when its last client leaves). A separate file:
// Xlib's macros must not meet the project's headers.
#pragma once

#include <string>

namespace dslam::enode {

class XDisplayHold {
 public:
  XDisplayHold();  // opens the display named by DISPLAY
  ~XDisplayHold();
  XDisplayHold(const XDisplayHold&) = delete;
  XDisplayHold& operator=(const XDisplayHold&) = delete;
  // "" when the display is open; otherwise why not. Without X11 at build time only DISPLAY
  // is checked.
  const std::string& problem() const { return problem_; }

 private:
  void* display_ = nullptr;  // Display*
  std::string problem_;
};

}  // namespace dslam::enode
