// Keeps X errors of the viewer window from exiting the enode (Xlib's default handler exits).
// A separate file: Xlib's macros (Status, Bool, ...) must not meet the project's headers.
#pragma once

namespace dslam::enode {

// Once per process; a no-op without X11 at build time.
void InstallXErrorHandler();

}  // namespace dslam::enode
