// Keeps X errors of the viewer window from exiting the enode (Xlib's default handler exits).
// A separate file: Xlib's macros (Status, Bool, ...) must not meet the project's headers.
#pragma once

namespace dslam::enode {

// Once per process; a no-op without X11 at build time.
void InstallXErrorHandler();

// Holds one connection to the X server for its lifetime. viz (VTK 9.1) closes its first
// connection while it builds the window and opens another right after; were that the only
// client, the server (Xvfb by default) would reset in between, the second open would fail,
// and VTK would crash on the null display. With this connection held, the server never
// sees its last client leave. ok() is false when the display cannot be opened (and always
// true without X11 at build time).
class XServerHold {
 public:
  XServerHold();
  ~XServerHold();
  XServerHold(const XServerHold&) = delete;
  XServerHold& operator=(const XServerHold&) = delete;
  bool ok() const;

 private:
  void* display_ = nullptr;
};

}  // namespace dslam::enode
