// Whether an X display can be opened, asked before a window toolkit tries: OpenCV's Qt
// backend aborts the process when it cannot connect. A separate file: Xlib's macros must not
// meet the project's headers.
#pragma once

#include <string>

namespace dslam::enode {

// "" when the display named by DISPLAY opens; otherwise why not. Without X11 at build time
// only DISPLAY is checked.
std::string XDisplayProblem();

}  // namespace dslam::enode
