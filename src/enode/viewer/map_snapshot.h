// Software pictures of a MapScene with OpenCV drawing (no display, no GPU): an orthographic
// view from above and a perspective view from behind and above the cameras, with a legend
// (owners, keyframe and point counts). "Above" is along the normal of the points' dominant
// plane (their direction of least spread), on the side the cameras are on: for a table-top
// scene the view straight down on the table, for a room the view down on the floor.
#pragma once

#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "enode/viewer/map_scene.h"

namespace dslam::enode {

struct SnapshotOptions {
  cv::Size size{960, 720};
  bool draw_edges = true;
  std::string title;  // first legend line
};

cv::Mat RenderTopView(const MapScene& scene, const SnapshotOptions& options = {});
cv::Mat RenderPerspectiveView(const MapScene& scene, const SnapshotOptions& options = {});

// Where the perspective snapshot looks from, for other views (the live viewer's start).
struct ViewPoint {
  Eigen::Vector3d eye, focus, up;  // up: screen up
  double radius = 1.0;             // the scene's size around `focus`
};
ViewPoint PerspectiveViewPoint(const MapScene& scene);

// Writes DIR/<name>_top.png and DIR/<name>_perspective.png.
common::Status WriteMapSnapshots(const MapScene& scene, const std::string& dir,
                                 const std::string& name, const SnapshotOptions& options = {});

}  // namespace dslam::enode
