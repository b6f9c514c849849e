// enode --save-map / --load-map: the node's own map (keyframes with image, exact inverse
// depth and variance, features, optimised poses; the pose graph) in the versioned map file
// of common/wire/map_file.h. The app saves it at the end of a run and, at the start, hands
// a loaded map to the optimisation thread (pose graph), the run recorder and the MapIndex
// (relocalisation), and starts the keyframe ids after the loaded ones.
#pragma once

#include <string>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/wire/map_file.h"
#include "enode/pipeline/run_recorder.h"

namespace dslam::enode {

// The keyframes of `node` in the snapshot, with their final (optimised) poses, and the
// optimisation thread's pose graph.
common::SavedMap CollectOwnMap(const RunSnapshot& snapshot, const common::PoseGraph& graph,
                               uint32_t node);

common::Status SaveMap(const RunSnapshot& snapshot, const common::PoseGraph& graph, uint32_t node,
                       const std::string& path);

// Reads `path` (and the journal beside it, left by a run that did not finish) and checks that the map is of `node` and was made with `camera` (the
// undistorted SLAM camera: same size and intrinsics), and that every pose-graph vertex has
// its keyframe.
common::Result<common::SavedMap> LoadMap(const std::string& path, uint32_t node,
                                         const common::PinholeCamera& camera);

// One past the largest local keyframe id of the map (0 for an empty map).
uint32_t NextLocalId(const common::SavedMap& map);
// One past the map's last sub-map index (1 when it has none): where the node's next
// sub-map after a tracking loss is numbered from.
uint32_t NextSubmap(const common::SavedMap& map);

}  // namespace dslam::enode
