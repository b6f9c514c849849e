#include "enode/tracking/tracking_reference.h"

#include <algorithm>
#include <vector>

#include <glog/logging.h>
#include <opencv2/core.hpp>

namespace dslam::enode {

namespace {

// Level l of the reference from its inverse depth d and variance v (w x h, 0 = none): every
// stride-th valid pixel in scan order, the first one included, so that at most
// max_points_per_level remain.
void SelectLevelPoints(const float* d, const float* v, int w, int h, int l,
                       const common::PinholeCamera& camera, const common::ImageLevel& img,
                       int max_points_per_level, ReferenceLevel* out) {
  const common::PinholeCamera cam = camera.Scaled(l);
  out->fx = static_cast<float>(cam.fx);
  out->fy = static_cast<float>(cam.fy);
  out->cx = static_cast<float>(cam.cx);
  out->cy = static_cast<float>(cam.cy);
  out->width = w;
  out->height = h;
  out->level = l;
  int count = 0;
  for (int y = 1; y < h - 1; ++y) {
    const float* row = d + static_cast<size_t>(y) * w;
    for (int x = 1; x < w - 1; ++x) count += row[x] > 0.f ? 1 : 0;
  }
  const int stride = max_points_per_level > 0 && count > max_points_per_level
                         ? (count + max_points_per_level - 1) / max_points_per_level
                         : 1;
  const size_t kept = static_cast<size_t>((count + stride - 1) / stride);
  for (std::vector<float>* a : {&out->ray_x, &out->ray_y, &out->inv_depth, &out->depth, &out->variance,
                                &out->intensity})
    a->reserve(kept);
  // Row by row: the valid pixels' columns first, without a branch (they are scattered), then
  // every stride-th of them in scan order.
  std::vector<int> columns(static_cast<size_t>(std::max(w - 2, 0)));
  int skip = 0;  // valid pixels still to pass over before the next one kept
  for (int y = 1; y < h - 1; ++y) {
    const float* row = d + static_cast<size_t>(y) * w;
    int n = 0;
    for (int x = 1; x < w - 1; ++x) {
      columns[n] = x;
      n += row[x] > 0.f ? 1 : 0;
    }
    for (int k = 0; k < n; ++k) {
      if (skip > 0) {
        --skip;
        continue;
      }
      skip = stride - 1;
      const int x = columns[k];
      const size_t j = static_cast<size_t>(y) * w + x;
      out->ray_x.push_back((x - out->cx) / out->fx);
      out->ray_y.push_back((y - out->cy) / out->fy);
      out->inv_depth.push_back(d[j]);
      out->depth.push_back(1.f / d[j]);
      out->variance.push_back(v[j]);
      out->intensity.push_back(img.intensity[j]);
    }
  }
}

}  // namespace

TrackingReferencePtr BuildTrackingReference(common::KeyframeId id,
                                            const common::Sim3d& world_from_kf,
                                            const common::PinholeCamera& camera,
                                            const common::ImagePyramid& pyramid,
                                            std::vector<float> inv_depth,
                                            const std::vector<float>& variance,
                                            int max_points_per_level, double timestamp_s) {
  auto ref = std::make_shared<TrackingReference>();
  ref->id = id;
  ref->world_from_kf = world_from_kf;
  ref->timestamp_s = timestamp_s;
  const int levels = pyramid.num_levels();
  ref->levels.resize(levels);
  const int w0 = pyramid.level(0).width, h0 = pyramid.level(0).height;
  CHECK_EQ(static_cast<size_t>(w0) * h0, inv_depth.size());
  CHECK_EQ(variance.size(), inv_depth.size());
  auto full = std::make_shared<const std::vector<float>>(std::move(inv_depth));
  ref->full_inv_depth = full;
  // Two independent tasks, each writing only its own levels (the same result on any number
  // of threads): level 0 and the mean inverse depth from the inputs themselves, and the
  // coarser levels, each from the 2x2 merges of the level before (inverse-variance weighted
  // mean of the block's valid pixels).
  auto finest = [&] {
    double sum_d = 0.0;
    int count_d = 0;
    for (const float x : *full) {  // without a branch: the valid pixels are scattered
      const bool valid = x > 0.f;
      sum_d += valid ? x : 0.f;
      count_d += valid;
    }
    ref->mean_inv_depth = count_d > 0 ? static_cast<float>(sum_d / count_d) : 1.f;
    SelectLevelPoints(full->data(), variance.data(), w0, h0, 0, camera, pyramid.level(0),
                      max_points_per_level, &ref->levels[0]);
  };
  auto coarser = [&] {
    const float* d = full->data();
    const float* v = variance.data();
    int w = w0;
    std::vector<float> merged_d[2], merged_v[2];
    for (int l = 1; l < levels; ++l) {
      const common::ImageLevel& img = pyramid.level(l);
      const int pw = w;
      w = img.width;
      const int h = img.height;
      std::vector<float>& nd = merged_d[l % 2];
      std::vector<float>& nv = merged_v[l % 2];
      nd.assign(static_cast<size_t>(w) * h, 0.f);
      nv.assign(nd.size(), 0.f);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          float sw = 0.f, swd = 0.f;
          int n = 0;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const size_t j = static_cast<size_t>(2 * y + dy) * pw + 2 * x + dx;
              const bool valid = d[j] > 0.f;
              const float iw = valid ? 1.f / v[j] : 0.f;
              sw += iw;
              swd += valid ? iw * d[j] : 0.f;
              n += valid;
            }
          const size_t o = static_cast<size_t>(y) * w + x;
          const float safe = n > 0 ? sw : 1.f;
          nd[o] = n > 0 ? swd / safe : 0.f;
          nv[o] = n > 0 ? n / safe : 0.f;
        }
      d = nd.data();
      v = nv.data();
      SelectLevelPoints(d, v, w, h, l, camera, img, max_points_per_level, &ref->levels[l]);
    }
  };
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
    for (int task = range.start; task < range.end; ++task) task == 0 ? finest() : coarser();
  }, 2);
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
