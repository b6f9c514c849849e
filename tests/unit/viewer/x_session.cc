#include "x_session.h"

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <X11/XKBlib.h>
#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <X11/extensions/XTest.h>
#include <X11/keysym.h>

namespace dslam::testing {
namespace {

Display* D(void* d) { return static_cast<Display*>(d); }

Window FindByName(Display* d, Window w, const std::string& name) {
  char* window_name = nullptr;
  if (XFetchName(d, w, &window_name) && window_name) {
    const bool match = name == window_name;
    XFree(window_name);
    if (match) {
      XWindowAttributes a;
      if (XGetWindowAttributes(d, w, &a) && a.map_state == IsViewable) return w;
    }
  }
  Window root = 0, parent = 0, *children = nullptr;
  unsigned n = 0;
  if (!XQueryTree(d, w, &root, &parent, &children, &n)) return 0;
  Window found = 0;
  for (unsigned i = 0; i < n && !found; ++i) found = FindByName(d, children[i], name);
  if (children) XFree(children);
  return found;
}

}  // namespace

std::unique_ptr<XSession> XSession::Open(std::string* why) {
  const char* name = std::getenv("DISPLAY");
  if (!name || !*name) {
    *why = "DISPLAY is not set";
    return nullptr;
  }
  Display* d = XOpenDisplay(name);
  if (!d) {
    *why = std::string("cannot open the X display ") + name;
    return nullptr;
  }
  int event = 0, error = 0, major = 0, minor = 0;
  if (!XTestQueryExtension(d, &event, &error, &major, &minor)) {
    XCloseDisplay(d);
    *why = "the X server has no XTest extension";
    return nullptr;
  }
  std::unique_ptr<XSession> s(new XSession);
  s->display_ = d;
  return s;
}

XSession::~XSession() {
  if (display_) XCloseDisplay(D(display_));
}

bool XSession::FindWindow(const std::string& title, double timeout_s) {
  Display* d = D(display_);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    window_ = FindByName(d, DefaultRootWindow(d), title);
    if (window_) {
      Window child = 0;
      XTranslateCoordinates(d, window_, DefaultRootWindow(d), 0, 0, &origin_x_, &origin_y_, &child);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

cv::Mat XSession::Grab(int width, int height) const {
  Display* d = D(display_);
  XImage* image =
      XGetImage(d, DefaultRootWindow(d), origin_x_, origin_y_, width, height, AllPlanes, ZPixmap);
  if (!image) return cv::Mat();
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const unsigned long p = XGetPixel(image, x, y);
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p & 0xff, (p >> 8) & 0xff, (p >> 16) & 0xff);
    }
  XDestroyImage(image);
  return bgr;
}

void XSession::Click(int x, int y) const {
  Display* d = D(display_);
  XTestFakeMotionEvent(d, -1, origin_x_ + x, origin_y_ + y, CurrentTime);
  XSync(d, False);
  XTestFakeButtonEvent(d, 1, True, CurrentTime);
  XTestFakeButtonEvent(d, 1, False, CurrentTime);
  XSync(d, False);
}

bool XSession::Key(const std::string& keysym) const {
  Display* d = D(display_);
  const KeySym sym = XStringToKeysym(keysym.c_str());
  if (sym == NoSymbol) return false;
  const KeyCode code = XKeysymToKeycode(d, sym);
  if (code == 0) return false;
  const bool shift = XkbKeycodeToKeysym(d, code, 0, 0) != sym;
  const KeyCode shift_code = XKeysymToKeycode(d, XK_Shift_L);
  if (shift) XTestFakeKeyEvent(d, shift_code, True, CurrentTime);
  XTestFakeKeyEvent(d, code, True, CurrentTime);
  XTestFakeKeyEvent(d, code, False, CurrentTime);
  if (shift) XTestFakeKeyEvent(d, shift_code, False, CurrentTime);
  XSync(d, False);
  return true;
}

}  // namespace dslam::testing
