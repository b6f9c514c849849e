// The picture the AR window shows (enode --ar-window), drawn without a display: the latest
// tracked frame, the semi-dense points of the keyframe it was tracked against (at most 12000
// drawn, evenly thinned), every virtual
// object (own and peers', enode/ar/ar_renderer.h) and, below the image, a help and a status
// line. Objects are placed through their anchor keyframe's pose: the latest map update's
// (optimised, or a peer's in this node's frame), else the pose tracking gave a keyframe
// still being mapped. Single-threaded: the window thread owns it.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"
#include "common/geometry/sim3.h"
#include "enode/ar/ar_interaction.h"
#include "enode/collab/map_update.h"

namespace dslam::enode {

// A tracked frame as the window gets it (app.cc makes it from RunRecorder::CurrentView).
struct ArLiveFrame {
  int index = 0;
  double timestamp_s = 0;
  cv::Mat grey;                 // CV_8UC1, undistorted; shared, never written
  common::KeyframeId keyframe;  // the keyframe it was tracked against
  common::Sim3d map_from_kf;    // that keyframe's pose when it was made
  common::Rigid3d frame_from_kf;
  std::shared_ptr<const std::vector<Eigen::Vector3d>> points_in_kf;  // its semi-dense points
};

struct ArOverlay {
  bool show_points = true;
  std::optional<uint64_t> selected;
  std::string status;  // second text line
};

struct ArPicture {
  cv::Mat bgr;  // the camera image (rows 0..height-1) and the text strip below it
  int image_rows = 0;
  std::vector<ArObjectOnScreen> objects;  // every object drawn (own and peers')
  int points_drawn = 0;
  int objects_not_anchored = 0;  // known, but their anchor keyframe's pose is not here yet
};

class ArView {
 public:
  ArView(const common::PinholeCamera& camera, uint32_t own_node)
      : camera_(camera), own_node_(own_node) {}

  // Keyframe poses and objects from now on.
  void SetMap(std::shared_ptr<const MapUpdate> map);
  ArPicture Draw(const ArLiveFrame& frame, const ArOverlay& overlay);
  // Before the first tracked frame.
  ArPicture DrawWaiting(const std::string& message, const ArOverlay& overlay) const;
  // The anchor pose used for `id` (nullopt: not known yet).
  std::optional<common::Sim3d> KeyframePose(common::KeyframeId id) const;

 private:
  void DrawStrip(const ArOverlay& overlay, ArPicture* picture) const;

  common::PinholeCamera camera_;
  uint32_t own_node_;
  std::shared_ptr<const MapUpdate> map_;
  std::map<common::KeyframeId, common::Sim3d> map_poses_;   // from map_
  std::map<common::KeyframeId, common::Sim3d> live_poses_;  // tracked against, not in map_ yet
};

// Splits `text` at " | " into lines no wider than `width_px` (OpenCV's simplex font).
std::vector<std::string> WrapText(const std::string& text, int width_px, double font_scale);

}  // namespace dslam::enode
