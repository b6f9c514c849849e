// Headless AR output (--ar-out DIR): each replayed frame with the semi-dense points of its
// keyframe and the virtual objects drawn at their map poses, as DIR/NNNNNN.png, plus
// DIR/objects.csv with the pixel where each object's anchor point was drawn in each frame
// (frame, timestamp, object id, owner, u, v), so tests can check where objects appear.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "enode/ar/ar_renderer.h"

namespace dslam::enode {

struct ArFrame {
  int index = 0;
  double timestamp_s = 0;
  cv::Mat grey;                     // the camera image (undistorted)
  common::Sim3d cam_from_map;       // this frame's pose
  std::vector<Eigen::Vector3d> points_in_map;  // semi-dense points to overlay (may be empty)
};

class ArOutput {
 public:
  common::Status Open(const std::string& dir, const common::PinholeCamera& camera);
  common::Status Write(const ArFrame& frame, const std::vector<PlacedObject>& objects);
  int frames_written() const { return frames_; }

 private:
  std::string dir_;
  common::PinholeCamera camera_;
  std::ofstream csv_;
  int frames_ = 0;
};

}  // namespace dslam::enode
