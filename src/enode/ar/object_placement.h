// Placing a virtual object on the surface under a pixel: the keyframe's semi-dense points
// are projected into the current view, those near the pixel give the surface (the plane most
// of them lie on, the nearest counting most) where the pixel's ray meets it, and its normal;
// the object is anchored to the keyframe.
// Scripted placement (--ar-script) and the AR window's clicks both end here.
#pragma once

#include <optional>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct PlacementOptions {
  double radius_px = 12.0;       // neighbourhood of the click
  int min_points = 6;            // fewer semi-dense points there: no surface
  // The surface is the plane most of the points nearest the pixel lie on, within this
  // fraction of their median depth (RANSAC over this many three-point planes).
  double plane_tolerance_rel = 0.005;
  int plane_hypotheses = 200;
  double size_rel_depth = 0.15;  // default cube edge, relative to the surface depth
};

// `cam_from_map` is the current view; the keyframe provides depth and the anchor. The
// returned object has anchor = keyframe.id and anchor_from_object set; id/owner are the
// caller's.
common::Result<common::VirtualObject> PlaceOnSurface(const common::Keyframe& keyframe,
                                                     const common::Sim3d& cam_from_map,
                                                     const common::PinholeCamera& camera,
                                                     const Eigen::Vector2d& pixel,
                                                     const PlacementOptions& options,
                                                     std::optional<double> size_rel = {});

// The same on a keyframe's semi-dense points given in its own coordinates (e.g. the depth
// tracking holds of a keyframe still being mapped): `cam_from_kf` is the current view.
common::Result<common::VirtualObject> PlaceOnPoints(const std::vector<Eigen::Vector3d>& points_in_kf,
                                                    common::KeyframeId anchor,
                                                    const common::Sim3d& cam_from_kf,
                                                    const common::PinholeCamera& camera,
                                                    const Eigen::Vector2d& pixel,
                                                    const PlacementOptions& options,
                                                    std::optional<double> size_rel = {});

}  // namespace dslam::enode
