// A small test camera and a keyframe looking at a plane, for the AR and collaboration tests:
// 320x240, f = 300; the plane is z = 2 in keyframe coordinates, with depth (and a small
// variance) at every second pixel in both directions.
#pragma once

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/map/map_types.h"

namespace dslam::testing {

inline common::PinholeCamera SmallCamera() {
  common::PinholeCamera c;
  c.width = 320;
  c.height = 240;
  c.fx = c.fy = 300;
  c.cx = 159.5;
  c.cy = 119.5;
  return c;
}

// `with_image`: a random texture as the keyframe image (for code that encodes keyframes).
inline common::Keyframe PlaneKeyframe(common::KeyframeId id, const common::Sim3d& map_from_kf,
                                      double timestamp_s = 1.0, bool with_image = false) {
  common::Keyframe kf;
  kf.id = id;
  kf.timestamp_s = timestamp_s;
  kf.camera = SmallCamera();
  kf.map_from_kf = map_from_kf;
  if (with_image) {
    kf.image = cv::Mat(240, 320, CV_8UC1);
    cv::randu(kf.image, 0, 255);
  }
  kf.inv_depth = cv::Mat::zeros(240, 320, CV_32FC1);
  kf.variance = cv::Mat::zeros(240, 320, CV_32FC1);
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2) {
      kf.inv_depth.at<float>(y, x) = 0.5f;
      kf.variance.at<float>(y, x) = 1e-4f;
    }
  return kf;
}

}  // namespace dslam::testing
