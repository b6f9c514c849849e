// The map as something to look at: semi-dense points and keyframe frustums in the node's
// map frame, each tagged with its owner, the pose-graph edges and the current camera. Built
// from MapUpdates (enode/collab/map_update.h) by whoever displays it: the map snapshots
// (map_snapshot.h) and the live viewer (map_viewer.h). Colours: own map in one pair (frustum,
// points), each peer in another, in the order the peers first appear.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/map/map_types.h"
#include "enode/collab/map_update.h"

namespace dslam::enode {

struct OwnerColours {
  cv::Scalar frustum;  // BGR
  cv::Scalar points;
};
// Slot 0 = own map (blue), then orange, green, magenta, yellow, cyan (repeating).
OwnerColours OwnerPalette(int slot);

struct SceneKeyframe {
  common::KeyframeId id;
  uint32_t owner = 0;
  common::Sim3d map_from_kf;
  common::PinholeCamera camera;
  double depth = 1.0;  // frustum length: median depth of its points, in map units
};

struct MapScene {
  uint32_t own_node = 0;
  std::vector<uint32_t> owners;          // own first, then peers in order of appearance
  std::vector<Eigen::Vector3f> points;   // map frame
  std::vector<uint8_t> point_slot;       // palette slot of each point's owner
  std::vector<SceneKeyframe> keyframes;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> edges;  // keyframe centres
  std::optional<common::Sim3d> current_camera;  // map_from_cam
  std::map<uint32_t, int> keyframes_per_owner;
  std::map<uint32_t, int> points_per_owner;

  int Slot(uint32_t owner) const;  // palette slot; 0 for the own node
};

struct SceneOptions {
  int max_points_per_keyframe = 3000;
  // Points whose variance is above this fraction of their squared inverse depth are left
  // out (unconverged estimates clutter the picture).
  double max_relative_std = 0.3;
};

// Keeps every keyframe's sampled points (keyframe coordinates) across updates, so a new
// update only transforms them. One per displaying thread.
class SceneBuilder {
 public:
  explicit SceneBuilder(SceneOptions options = {}) : options_(options) {}
  MapScene Build(const MapUpdate& update, const std::optional<common::Sim3d>& current_camera);

 private:
  struct Cached {
    std::vector<Eigen::Vector3f> points_in_kf;
    double median_depth = 1.0;
  };
  const Cached& PointsOf(const common::Keyframe& kf);

  SceneOptions options_;
  std::map<common::KeyframeId, Cached> cache_;
};

}  // namespace dslam::enode
