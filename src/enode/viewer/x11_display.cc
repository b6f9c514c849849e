#include "enode/viewer/x11_display.h"

#include <cstdlib>

#ifdef DSLAM_HAVE_X11
#include <X11/Xlib.h>
#endif

namespace dslam::enode {

std::string XDisplayProblem() {
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display) return "DISPLAY is not set";
#ifdef DSLAM_HAVE_X11
  Display* d = XOpenDisplay(display);
  if (!d) return std::string("cannot open the X display '") + display + "'";
  XCloseDisplay(d);
#endif
  return "";
}

}  // namespace dslam::enode
