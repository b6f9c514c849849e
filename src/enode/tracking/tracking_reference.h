// The current keyframe as tracking sees it: an immutable snapshot (built by the mapping
// thread, read by the tracking thread) of the semi-dense points on every pyramid level, in
// structure-of-arrays layout so that one tracking iteration is one linear pass.
#pragma once

#include <memory>
#include <vector>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/sim3.h"
#include "common/image/image_pyramid.h"
#include "common/map/keyframe_id.h"

namespace dslam::enode {

struct ReferenceLevel {
  float fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  int level = 0;  // pyramid level (pixel offsets are 2^level times smaller than level 0's)
  // One entry per point: normalised ray (x/z, y/z), inverse depth (and depth = 1 / it, to
  // avoid divisions), its variance and the
  // keyframe's intensity at the point.
  std::vector<float> ray_x, ray_y, inv_depth, depth, variance, intensity;
  size_t size() const { return ray_x.size(); }
};

struct TrackingReference {
  common::KeyframeId id;
  // Pose of the keyframe in the node's map, fixed when the keyframe is created.
  common::Sim3d world_from_kf;
  float mean_inv_depth = 1.f;
  double timestamp_s = -1.0;  // the keyframe's frame time (-1: not given)
  std::vector<ReferenceLevel> levels;
  // The whole level-0 inverse depth (width x height, 0 = no depth), before levels[0] was
  // thinned to max_points_per_level: what the AR window draws and places cubes on.
  std::shared_ptr<const std::vector<float>> full_inv_depth;
};
using TrackingReferencePtr = std::shared_ptr<const TrackingReference>;

// Builds the per-level points from a level-0 inverse depth / variance (0 = no depth); the
// inverse depth becomes full_inv_depth (pass it by std::move when it is not needed after).
// Coarser levels merge each 2x2 block of valid pixels (inverse-variance weighted mean).
// A level with more than max_points_per_level points keeps an evenly spread subset (every
// k-th point in scan order), which bounds the tracking cost per frame.
TrackingReferencePtr BuildTrackingReference(common::KeyframeId id,
                                            const common::Sim3d& world_from_kf,
                                            const common::PinholeCamera& camera,
                                            const common::ImagePyramid& pyramid,
                                            std::vector<float> inv_depth,
                                            const std::vector<float>& variance,
                                            int max_points_per_level = 0,
                                            double timestamp_s = -1.0);

// The keyframe's semi-dense points in its own coordinates, from full_inv_depth (every pixel
// with depth; else the thinned finest level): what the AR window draws and places on.
std::vector<Eigen::Vector3d> ReferencePoints(const TrackingReference& reference);

}  // namespace dslam::enode
