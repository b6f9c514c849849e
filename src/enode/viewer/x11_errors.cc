#include "enode/viewer/x11_errors.h"

#include <mutex>

#ifdef DSLAM_HAVE_X11
#include <X11/Xlib.h>
#include <glog/logging.h>
#endif

namespace dslam::enode {

#ifdef DSLAM_HAVE_X11
namespace {
// viz's Viz3d::close() finalises the window and then asks VTK to end its event loop, which
// sends an event to the window just destroyed (BadWindow on X_SendEvent): harmless, and it
// must not take the SLAM process down. Other X errors are logged and ignored too.
int OnXError(Display* display, XErrorEvent* error) {
  constexpr int kXSendEvent = 25;
  if (error->error_code == BadWindow && error->request_code == kXSendEvent) return 0;
  char text[256] = {0};
  XGetErrorText(display, error->error_code, text, sizeof(text) - 1);
  LOG(WARNING) << "[viewer] X error ignored: " << text << " (request "
               << static_cast<int>(error->request_code) << ")";
  return 0;
}
}  // namespace
#endif

void InstallXErrorHandler() {
#ifdef DSLAM_HAVE_X11
  static std::once_flag once;
  std::call_once(once, [] { XSetErrorHandler(&OnXError); });
#endif
}

}  // namespace dslam::enode
