// A feature's depth uncertainty, read where the mnode, the joined map and the wire need it.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/map/map_types.h"

namespace dslam::common {

// Standard deviation of feature `index`'s depth z, from the keyframe's inverse-depth
// variance at the semi-dense pixel the point was taken from (within `radius_px` of the
// keypoint, the one whose inverse depth is closest to the point's): sigma_z = z^2 sigma_d.
// The feature's own depth_sigma when it carries one (a keyframe that travelled without its
// depth maps); 0 when the keyframe has no depth there.
inline double FeatureDepthSigma(const Keyframe& kf, int index, int radius_px = 2) {
  if (index < 0 || index >= static_cast<int>(kf.features.size())) return 0.0;
  const Feature& f = kf.features[index];
  if (f.depth_sigma > 0.f) return f.depth_sigma;
  const double z = f.point_in_kf.z();
  if (!(z > 0.0) || kf.inv_depth.empty() || kf.variance.size() != kf.inv_depth.size() ||
      kf.inv_depth.type() != CV_32FC1 || kf.variance.type() != CV_32FC1)
    return 0.0;
  // Maps smaller than the camera (decimated depth) are sampled at the scaled position.
  const double sx = kf.camera.width > 0 ? static_cast<double>(kf.inv_depth.cols) / kf.camera.width : 1.0;
  const double sy = kf.camera.height > 0 ? static_cast<double>(kf.inv_depth.rows) / kf.camera.height : 1.0;
  const int u0 = static_cast<int>(std::lround(f.px.x() * sx));
  const int v0 = static_cast<int>(std::lround(f.px.y() * sy));
  const double d_point = 1.0 / z;
  double best = std::numeric_limits<double>::max(), variance = -1.0;
  for (int v = std::max(0, v0 - radius_px); v <= std::min(kf.inv_depth.rows - 1, v0 + radius_px); ++v)
    for (int u = std::max(0, u0 - radius_px); u <= std::min(kf.inv_depth.cols - 1, u0 + radius_px); ++u) {
      const float d = kf.inv_depth.at<float>(v, u), var = kf.variance.at<float>(v, u);
      if (!(d > 0.f) || !(var > 0.f)) continue;
      const double gap = std::abs(d - d_point);
      if (gap < best) {
        best = gap;
        variance = var;
      }
    }
  if (variance <= 0.0) return 0.0;
  return z * z * std::sqrt(variance);
}

}  // namespace dslam::common
