// Draws virtual objects (cubes) into a camera image: filled faces with simple shading,
// far faces first, and outlines. Pure function of the image, the camera and the poses.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/sim3.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct PlacedObject {
  common::VirtualObject object;
  common::Sim3d map_from_object;  // resolved through the anchor keyframe's current pose
};

// The 8 cube corners in object coordinates: the cube sits on the object's x-y plane
// (z from 0 to size, z along the surface normal), centred on the origin in x and y.
std::vector<Eigen::Vector3d> CubeCorners(double size);

// Pixel of the object's anchor point (its origin) in the camera; nullopt when behind.
std::optional<Eigen::Vector2d> ProjectObjectOrigin(const common::PinholeCamera& camera,
                                                   const common::Sim3d& cam_from_map,
                                                   const PlacedObject& object);

// Renders into `bgr` (CV_8UC3). Objects entirely behind the camera are skipped.
void RenderObjects(cv::Mat& bgr, const common::PinholeCamera& camera,
                   const common::Sim3d& cam_from_map, const std::vector<PlacedObject>& objects);

}  // namespace dslam::enode
