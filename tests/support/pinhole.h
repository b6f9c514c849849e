// A distortion-free pinhole camera for tests: focal length `f` pixels, principal point at the
// image centre (pixel centres at integers, so (w - 1) / 2).
#pragma once

#include "common/camera/pinhole_camera.h"

namespace dslam::testing {

inline common::PinholeCamera CentredPinhole(int width, int height, double f) {
  common::PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return c;
}

}  // namespace dslam::testing
