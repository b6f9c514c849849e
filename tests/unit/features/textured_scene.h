// Test helper: a textured plane rendered by a pinhole camera with exact semi-dense inverse
// depth, for feature, database, constraint-search and relocalisation tests. Deterministic
// for a given seed.
#pragma once

#include <random>

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"
#include "common/map/map_types.h"

namespace dslam::test {

// 640x480, f = 500, principal point at the centre.
common::PinholeCamera TestCamera();

// Blob noise at several scales plus random shapes (good for SIFT and ORB), CV_8UC1.
cv::Mat MakeTexture(int width, int height, uint32_t seed);

// The plane z = 0 of the world carries `texture`, centred at the origin, `texel_m` per texel.
struct TexturedPlane {
  cv::Mat texture;
  double texel_m = 0.004;
};
TexturedPlane MakePlane(uint32_t seed, int size_px = 1024, double texel_m = 0.004);

struct RenderedView {
  cv::Mat image;      // CV_8UC1
  cv::Mat inv_depth;  // CV_32FC1, 0 where there is no depth
  cv::Mat variance;   // CV_32FC1, 0 where there is no depth
};

// Renders the plane from `cam_from_world`. Depth is given where the image gradient exceeds
// `min_gradient` (semi-dense) with variance `variance_per_inv_depth` * inverse depth.
RenderedView RenderPlane(const TexturedPlane& plane, const common::PinholeCamera& camera,
                         const common::Rigid3d& cam_from_world, float min_gradient = 8.f,
                         float variance_per_inv_depth = 1e-3f);

// The exact inverse depth of the plane at pixel `px` (0 if the ray misses it).
double PlaneInvDepth(const common::PinholeCamera& camera, const common::Rigid3d& cam_from_world,
                     const Eigen::Vector2d& px);

// A camera looking down +z of the world at the plane from `height` above it, at (x, y),
// rotated by `yaw_rad` about the optical axis and tilted by `tilt_rad` about its x axis.
common::Rigid3d LookAtPlane(double x, double y, double height, double yaw_rad = 0.0,
                            double tilt_rad = 0.0);

// A keyframe of the rendered view with map_from_kf = world_from_cam, and its depth scaled
// by `depth_scale` (the keyframe's depth unit is world units / depth_scale).
common::Keyframe MakeKeyframe(common::KeyframeId id, const TexturedPlane& plane,
                              const common::PinholeCamera& camera,
                              const common::Rigid3d& cam_from_world, double depth_scale = 1.0);

// SIFT-like random descriptors: non-negative, L2 norm 512 (as OpenCV's SIFT).
cv::Mat RandomSiftDescriptors(int n, std::mt19937* rng);

}  // namespace dslam::test
