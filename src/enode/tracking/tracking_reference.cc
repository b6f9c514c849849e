#include "enode/tracking/tracking_reference.h"

#include <glog/logging.h>

namespace dslam::enode {

TrackingReferencePtr BuildTrackingReference(common::KeyframeId id,
                                            const common::Sim3d& world_from_kf,
                                            const common::PinholeCamera& camera,
                                            const common::ImagePyramid& pyramid,
                                            const std::vector<float>& inv_depth,
                                            const std::vector<float>& variance,
                                            int max_points_per_level) {
  auto ref = std::make_shared<TrackingReference>();
  ref->id = id;
  ref->world_from_kf = world_from_kf;
  const int levels = pyramid.num_levels();
  ref->levels.resize(levels);
  // Per-level dense buffers of (sum d/v, sum 1/v, count), merged level by level.
  int w = pyramid.level(0).width, h = pyramid.level(0).height;
  CHECK_EQ(static_cast<size_t>(w) * h, inv_depth.size());
  ref->full_inv_depth = std::make_shared<const std::vector<float>>(inv_depth);
  std::vector<float> d(inv_depth), v(variance);
  double sum_d = 0.0;
  int count_d = 0;
  for (size_t i = 0; i < d.size(); ++i)
    if (d[i] > 0.f) {
      sum_d += d[i];
      ++count_d;
    }
  ref->mean_inv_depth = count_d > 0 ? static_cast<float>(sum_d / count_d) : 1.f;
  for (int l = 0; l < levels; ++l) {
    const common::ImageLevel& img = pyramid.level(l);
    if (l > 0) {
      const int pw = w;
      w = img.width;
      h = img.height;
      std::vector<float> nd(static_cast<size_t>(w) * h, 0.f), nv(nd.size(), 0.f);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          float sw = 0.f, swd = 0.f;
          int n = 0;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const size_t j = static_cast<size_t>(2 * y + dy) * pw + 2 * x + dx;
              if (d[j] <= 0.f) continue;
              const float iw = 1.f / v[j];
              sw += iw;
              swd += iw * d[j];
              ++n;
            }
          if (n == 0) continue;
          nd[static_cast<size_t>(y) * w + x] = swd / sw;
          nv[static_cast<size_t>(y) * w + x] = n / sw;
        }
      d.swap(nd);
      v.swap(nv);
    }
    const common::PinholeCamera cam = camera.Scaled(l);
    ReferenceLevel& out = ref->levels[l];
    out.fx = static_cast<float>(cam.fx);
    out.fy = static_cast<float>(cam.fy);
    out.cx = static_cast<float>(cam.cx);
    out.cy = static_cast<float>(cam.cy);
    out.width = w;
    out.height = h;
    int count = 0;
    for (int y = 1; y < h - 1; ++y)
      for (int x = 1; x < w - 1; ++x) count += d[static_cast<size_t>(y) * w + x] > 0.f ? 1 : 0;
    const int stride = max_points_per_level > 0 && count > max_points_per_level
                           ? (count + max_points_per_level - 1) / max_points_per_level
                           : 1;
    int seen = 0;
    for (int y = 1; y < h - 1; ++y)
      for (int x = 1; x < w - 1; ++x) {
        const size_t j = static_cast<size_t>(y) * w + x;
        if (d[j] <= 0.f) continue;
        if (seen++ % stride != 0) continue;
        out.ray_x.push_back((x - out.cx) / out.fx);
        out.ray_y.push_back((y - out.cy) / out.fy);
        out.inv_depth.push_back(d[j]);
        out.depth.push_back(1.f / d[j]);
        out.variance.push_back(v[j]);
        out.intensity.push_back(img.intensity[j]);
      }
  }
  return ref;
}

std::vector<Eigen::Vector3d> ReferencePoints(const TrackingReference& reference) {
  std::vector<Eigen::Vector3d> out;
  if (reference.levels.empty()) return out;
  const ReferenceLevel& l = reference.levels[0];
  if (const auto& full = reference.full_inv_depth;
      full && full->size() == static_cast<size_t>(l.width) * l.height) {
    for (int y = 0; y < l.height; ++y)
      for (int x = 0; x < l.width; ++x) {
        const float d = (*full)[static_cast<size_t>(y) * l.width + x];
        if (d > 0.f) out.emplace_back((x - l.cx) / l.fx / d, (y - l.cy) / l.fy / d, 1.0 / d);
      }
    return out;
  }
  out.reserve(l.size());
  for (size_t i = 0; i < l.size(); ++i)
    out.emplace_back(l.ray_x[i] * l.depth[i], l.ray_y[i] * l.depth[i], l.depth[i]);
  return out;
}

}  // namespace dslam::enode
