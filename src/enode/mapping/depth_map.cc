#include "enode/mapping/depth_map.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <glog/logging.h>

namespace dslam::enode {

DepthMap::DepthMap(const common::PinholeCamera& camera,
                   std::shared_ptr<const common::ImagePyramid> pyramid, DepthMapOptions options)
    : camera_(camera), pyramid_(std::move(pyramid)), options_(options) {
  const common::ImageLevel& l0 = pyramid_->level(0);
  width_ = l0.width;
  height_ = l0.height;
  CHECK_EQ(width_, camera.width);
  CHECK_EQ(height_, camera.height);
  pixels_.assign(static_cast<size_t>(width_) * height_, DepthPixel());
  const float g2min = options_.stereo.min_gradient * options_.stereo.min_gradient;
  for (int y = 3; y < height_ - 3; ++y)
    for (int x = 3; x < width_ - 3; ++x) {
      const int i = y * width_ + x;
      if (l0.gradient_sq[i] >= g2min) candidates_.push_back(i);
    }
}

void DepthMap::SetHypothesis(int x, int y, float inv_depth, float variance, int validity) {
  DepthPixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
  p.inv_depth = inv_depth;
  p.variance = variance;
  p.validity = validity;
  p.smoothed = inv_depth;
  p.valid = inv_depth > 0.f && variance > 0.f;
}

void DepthMap::ObservePixel(int i, const EpipolarStereo& stereo, float n2, float mean_id,
                            bool create, int turn, ObserveStats* stats) {
  DepthPixel& p = pixels_[i];
  const int x = i % width_, y = i / width_;
  if (p.valid) {
    if (options_.converged_stride > 1 && p.validity >= options_.validity_max &&
        (x + y + turn) % options_.converged_stride != 0) {
      ++stats->skipped;
      return;
    }
    const float sd = std::sqrt(p.variance);
    const float lo = std::max(p.inv_depth - 2.f * sd, options_.min_inv_depth * 0.5f);
    const float hi = p.inv_depth + 2.f * sd;
    const StereoResult r = stereo.Search(x, y, lo, hi);
    if (r.status == StereoStatus::kOk) {
      const float prior_var = p.variance * options_.prediction_var_growth;
      const float diff = r.inv_depth - p.inv_depth;
      if (diff * diff > n2 * (prior_var + r.variance)) {
        p.variance = prior_var * 1.1f;
        if (--p.validity <= 0) p.valid = false;
        ++stats->failed;
        return;
      }
      p.inv_depth = (r.variance * p.inv_depth + prior_var * r.inv_depth) / (prior_var + r.variance);
      p.variance = prior_var * r.variance / (prior_var + r.variance);
      p.validity = std::min(p.validity + 1, options_.validity_max);
      ++stats->updated;
    } else if (r.status == StereoStatus::kBadMatch || r.status == StereoStatus::kAmbiguous) {
      if (r.status == StereoStatus::kBadMatch && --p.validity <= 0) p.valid = false;
      ++stats->failed;
    } else {
      ++stats->skipped;
    }
  } else if (create) {
    const StereoResult r =
        stereo.Search(x, y, options_.min_inv_depth, options_.max_inv_depth * mean_id);
    if (r.status != StereoStatus::kOk || r.variance > options_.max_initial_variance * mean_id * mean_id)
      return;
    p.inv_depth = r.inv_depth;
    p.variance = r.variance;
    p.validity = options_.validity_initial;
    p.valid = true;
    p.smoothed = 0.f;
    ++stats->created;
  }
}

ObserveStats DepthMap::Observe(const common::ImagePyramid& frame,
                               const common::Rigid3d& frame_from_kf, float affine_a,
                               float affine_b, bool create, const common::Vignette* vignette) {
  ObserveStats stats;
  const float mean_id = MeanInvDepth();
  if (frame_from_kf.translation.norm() * (mean_id > 0.f ? mean_id : 1.f) <
      options_.min_relative_baseline)
    return stats;
  EpipolarStereo stereo(camera_, pyramid_->level(0), frame.level(0), frame_from_kf, affine_a,
                        affine_b, options_.stereo, vignette);
  const float n2 = options_.outlier_sigmas * options_.outlier_sigmas;
  const int turn = observed_frames_++;
  // Every pixel's update reads the images and writes that pixel only, so the candidates are
  // searched in parallel chunks (a fixed split: the same result on any number of threads);
  // the counts are summed afterwards.
  const int num_candidates = static_cast<int>(candidates_.size());
  const int chunks = std::max(1, std::min(kObserveChunks, num_candidates / 256));
  std::vector<ObserveStats> chunk_stats(chunks);
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
    for (int c = range.start; c < range.end; ++c) {
      ObserveStats& st = chunk_stats[c];
      const int begin = static_cast<int>(static_cast<int64_t>(num_candidates) * c / chunks);
      const int end = static_cast<int>(static_cast<int64_t>(num_candidates) * (c + 1) / chunks);
      for (int k = begin; k < end; ++k) ObservePixel(candidates_[k], stereo, n2, mean_id, create, turn, &st);
    }
  }, chunks);
  for (const ObserveStats& st : chunk_stats) {
    stats.updated += st.updated;
    stats.created += st.created;
    stats.failed += st.failed;
    stats.skipped += st.skipped;
  }
  return stats;
}

void DepthMap::RegulariseRows(int y0, int y1, const float* depth, const float* variance,
                              const float* weight, float* smoothed, char* keep) const {
  const int rad = options_.regularise_radius;
  const int x0 = rad, x1 = width_ - rad, n = x1 - x0;
  if (n <= 0) return;
  // One row at a time, neighbour by neighbour over the whole row: every pixel sums its
  // neighbours in the same order as a per-pixel loop would (the same result to the bit),
  // and the inner loop takes four pixels at a time. Pixels without depth are computed and
  // ignored.
  std::vector<float> sw_row(n), swd_row(n);
  std::vector<int> count_row(n);
  float* __restrict sw = sw_row.data();
  float* __restrict swd = swd_row.data();
  int* __restrict count = count_row.data();
  for (int y = std::max(y0, rad); y < std::min(y1, height_ - rad); ++y) {
    const size_t row = static_cast<size_t>(y) * width_ + x0;
    const float* d = depth + row;
    const float* v = variance + row;
    for (int x = 0; x < n; ++x) {
      sw[x] = weight[row + x];
      swd[x] = d[x] / (d[x] > 0.f ? v[x] : 1.f);
      count[x] = 0;
    }
    for (int dy = -rad; dy <= rad; ++dy)
      for (int dx = -rad; dx <= rad; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const ptrdiff_t off = static_cast<ptrdiff_t>(dy) * width_ + dx;
        const float* q = d + off;
        const float* vq = v + off;
        const float* wq = weight + row + off;
        int x = 0;
#ifdef __SSE2__
        const __m128 zero = _mm_setzero_ps(), four = _mm_set1_ps(4.f);
        for (; x + 4 <= n; x += 4) {
          const __m128 qx = _mm_loadu_ps(q + x), w = _mm_loadu_ps(wq + x);
          const __m128 diff = _mm_sub_ps(qx, _mm_loadu_ps(d + x));
          const __m128 bound = _mm_mul_ps(four, _mm_add_ps(_mm_loadu_ps(v + x), _mm_loadu_ps(vq + x)));
          const __m128 use = _mm_and_ps(_mm_cmpgt_ps(qx, zero), _mm_cmple_ps(_mm_mul_ps(diff, diff), bound));
          _mm_storeu_ps(sw + x, _mm_add_ps(_mm_loadu_ps(sw + x), _mm_and_ps(use, w)));
          _mm_storeu_ps(swd + x, _mm_add_ps(_mm_loadu_ps(swd + x), _mm_and_ps(use, _mm_mul_ps(w, qx))));
          const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(count + x));
          _mm_storeu_si128(reinterpret_cast<__m128i*>(count + x), _mm_sub_epi32(c, _mm_castps_si128(use)));
        }
#endif
        for (; x < n; ++x) {
          const float diff = q[x] - d[x];
          const bool use = q[x] > 0.f && diff * diff <= 4.f * (v[x] + vq[x]);
          sw[x] += use ? wq[x] : 0.f;
          swd[x] += use ? wq[x] * q[x] : 0.f;
          count[x] += use ? 1 : 0;
        }
      }
    for (int x = 0; x < n; ++x) {
      if (!(d[x] > 0.f) || count[x] < options_.min_neighbours) continue;
      smoothed[row + x] = swd[x] / sw[x];
      keep[row + x] = 1;
    }
  }
}

void DepthMap::Regularise() {
  // Dense copies of the valid hypotheses (0 = none) and their weights, so that the
  // neighbourhood loop reads three packed arrays and divides once per pixel.
  const size_t n = pixels_.size();
  std::vector<float> depth(n, 0.f), variance(n, 0.f), weight(n, 0.f);
  for (size_t i = 0; i < n; ++i)
    if (pixels_[i].valid) {
      depth[i] = pixels_[i].inv_depth;
      variance[i] = pixels_[i].variance;
      weight[i] = 1.f / pixels_[i].variance;
    }
  std::vector<float> smoothed(n, 0.f);
  std::vector<char> keep(n, 0);
  // Bands of rows in parallel: each reads the packed arrays and writes its own pixels'
  // smoothed/keep, so the result does not depend on the split or the number of threads.
  const int bands = std::max(1, std::min(kObserveChunks, height_ / 16));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b)
      RegulariseRows(height_ * b / bands, height_ * (b + 1) / bands, depth.data(),
                     variance.data(), weight.data(), smoothed.data(), keep.data());
  }, bands);
  for (size_t i = 0; i < n; ++i) {
    if (!pixels_[i].valid) continue;
    if (!keep[i]) {
      pixels_[i].valid = false;
      continue;
    }
    pixels_[i].smoothed = smoothed[i];
    if (options_.regularise_in_place) pixels_[i].inv_depth = smoothed[i];
  }
}

std::unique_ptr<DepthMap> DepthMap::Propagate(
    const common::Rigid3d& new_from_this,
    std::shared_ptr<const common::ImagePyramid> new_pyramid) const {
  auto out = std::make_unique<DepthMap>(camera_, std::move(new_pyramid), options_);
  const Eigen::Matrix3f R = new_from_this.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = new_from_this.translation.cast<float>();
  const common::ImageLevel& old_img = pyramid_->level(0);
  const common::ImageLevel& new_img = out->pyramid_->level(0);
  const float g2min = 0.25f * options_.stereo.min_gradient * options_.stereo.min_gradient;
  const float fx = camera_.fx, fy = camera_.fy, cx = camera_.cx, cy = camera_.cy;
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const DepthPixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
      if (!p.valid) continue;
      const Eigen::Vector3f ray((x - cx) / fx, (y - cy) / fy, 1.f);
      const Eigen::Vector3f q = R * ray + t * p.inv_depth;  // point * inverse depth
      if (q.z() <= 1e-6f) continue;
      const float new_d = p.inv_depth / q.z();
      const int u = static_cast<int>(std::lround(fx * q.x() / q.z() + cx));
      const int v = static_cast<int>(std::lround(fy * q.y() / q.z() + cy));
      if (u < 2 || v < 2 || u >= width_ - 2 || v >= height_ - 2) continue;
      const size_t j = static_cast<size_t>(v) * width_ + u;
      if (new_img.gradient_sq[j] < g2min) continue;
      if (std::abs(new_img.intensity[j] - old_img.intensity[static_cast<size_t>(y) * width_ + x]) >
          options_.max_propagation_intensity_diff)
        continue;
      const float ratio = new_d / p.inv_depth;
      const float new_var = p.variance * ratio * ratio * ratio * ratio +
                            new_d * new_d * options_.propagation_noise * options_.propagation_noise;
      DepthPixel& dst = out->pixels_[j];
      if (dst.valid) {
        const float diff = new_d - dst.inv_depth;
        if (diff * diff > 4.f * (new_var + dst.variance)) {
          // Occlusion: keep the closer point.
          if (new_d < dst.inv_depth) continue;
        } else {
          // Same surface: fuse the two.
          const float d = (dst.variance * new_d + new_var * dst.inv_depth) / (new_var + dst.variance);
          dst.variance = new_var * dst.variance / (new_var + dst.variance);
          dst.inv_depth = d;
          dst.validity = std::max(dst.validity, p.validity);
          continue;
        }
      }
      dst.inv_depth = new_d;
      dst.variance = new_var;
      dst.validity = p.validity;
      dst.valid = true;
      dst.smoothed = 0.f;
    }
  return out;
}

int DepthMap::NumValid() const {
  int n = 0;
  for (const DepthPixel& p : pixels_) n += p.valid ? 1 : 0;
  return n;
}

float DepthMap::MeanInvDepth() const {
  double s = 0.0;
  int n = 0;
  for (const DepthPixel& p : pixels_)
    if (p.valid) {
      s += p.inv_depth;
      ++n;
    }
  return n > 0 ? static_cast<float>(s / n) : 1.f;
}

void DepthMap::ScaleInvDepth(float factor) {
  for (DepthPixel& p : pixels_) {
    p.inv_depth *= factor;
    p.smoothed *= factor;
    p.variance *= factor * factor;
  }
}

void DepthMap::ScaleInvDepth(const std::function<float(int, int, float)>& factor) {
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      DepthPixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
      if (!(p.inv_depth > 0.f)) continue;  // no depth: nothing to scale
      const float f = factor(x, y, p.inv_depth);
      p.inv_depth *= f;
      p.smoothed *= f;
      p.variance *= f * f;
    }
}

void DepthMap::Export(std::vector<float>* inv_depth, std::vector<float>* variance) const {
  inv_depth->resize(pixels_.size());
  variance->resize(pixels_.size());
  float* d = inv_depth->data();
  float* v = variance->data();
  for (size_t i = 0; i < pixels_.size(); ++i) {  // selects, not branches (scattered pixels)
    const DepthPixel& p = pixels_[i];
    const float value = p.smoothed > 0.f ? p.smoothed : p.inv_depth;
    d[i] = p.valid ? value : 0.f;
    v[i] = p.valid ? p.variance : 0.f;
  }
}

}  // namespace dslam::enode
