#include "enode/viewer/x11_display.h"

#include <cstdlib>

#ifdef DSLAM_HAVE_X11
#include <X11/Xlib.h>
#endif

namespace dslam::enode {

XDisplayHold::XDisplayHold() {
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display) {
    problem_ = "DISPLAY is not set";
    return;
  }
#ifdef DSLAM_HAVE_X11
  display_ = XOpenDisplay(display);
  if (!display_) problem_ = std::string("cannot open the X display '") + display + "'";
#endif
}

XDisplayHold::~XDisplayHold() {
#ifdef DSLAM_HAVE_X11
  if (display_) XCloseDisplay(static_cast<Display*>(display_));
#endif
}

}  // namespace dslam::enode
