#include "enode/mapping/epipolar_stereo.h"

#include <algorithm>
#include <cmath>

#include "common/image/interpolation.h"

namespace dslam::enode {

EpipolarStereo::EpipolarStereo(const common::PinholeCamera& camera,
                               const common::ImageLevel& keyframe,
                               const common::ImageLevel& frame,
                               const common::Rigid3d& frame_from_kf, float affine_a,
                               float affine_b, const StereoOptions& options)
    : camera_(camera), kf_(keyframe), frame_(frame), a_(affine_a), b_(affine_b),
      options_(options) {
  R_ = frame_from_kf.rotation.toRotationMatrix().cast<float>();
  t_ = frame_from_kf.translation.cast<float>();
  centre_in_kf_ = -(R_.transpose() * t_);
  fx_ = static_cast<float>(camera.fx);
  fy_ = static_cast<float>(camera.fy);
  cx_ = static_cast<float>(camera.cx);
  cy_ = static_cast<float>(camera.cy);
  baseline_ = t_.norm();
}

float EpipolarStereo::InvDepthAt(const Eigen::Vector3f& A, float u, float v, bool use_x) const {
  // Frame pixel of inverse depth d: proj(A + d t) with A = R * ray. Solve for d.
  if (use_x) {
    const float un = (u - cx_) / fx_;
    return (A.x() - un * A.z()) / (un * t_.z() - t_.x());
  }
  const float vn = (v - cy_) / fy_;
  return (A.y() - vn * A.z()) / (vn * t_.z() - t_.y());
}

StereoResult EpipolarStereo::Search(int x, int y, float d_min, float d_max) const {
  StereoResult res;
  const int w = kf_.width;
  if (x < 3 || y < 3 || x >= w - 3 || y >= kf_.height - 3) return res;
  const common::Texel& tp = kf_.texels[static_cast<size_t>(y) * w + x];
  const float g2 = tp.gx * tp.gx + tp.gy * tp.gy;
  if (g2 < options_.min_gradient * options_.min_gradient) return res;
  // Epipolar direction in the keyframe, towards the frame's centre (valid when the epipole
  // is at infinity too).
  const Eigen::Vector3f& C = centre_in_kf_;
  float lx = fx_ * C.x() - (x - cx_) * C.z();
  float ly = fy_ * C.y() - (y - cy_) * C.z();
  const float l_len2 = lx * lx + ly * ly;
  if (l_len2 < 1e-12f) return res;
  // Too close to the epipole (in pixels): depth is not observable.
  const float l_len = std::sqrt(l_len2);
  if (C.z() != 0.f) {
    const float ex = fx_ * C.x() / C.z() + cx_ - x, ey = fy_ * C.y() / C.z() + cy_ - y;
    if (ex * ex + ey * ey < options_.min_epipole_distance_px * options_.min_epipole_distance_px)
      return res;
  }
  lx /= l_len;
  ly /= l_len;
  const float epl_grad = tp.gx * lx + tp.gy * ly;
  if (epl_grad * epl_grad < options_.min_epl_gradient * options_.min_epl_gradient) return res;
  if (epl_grad * epl_grad < options_.min_epl_angle_cos * options_.min_epl_angle_cos * g2)
    return res;

  // Epipolar segment in the frame, far end (d_min) to near end (d_max).
  const Eigen::Vector3f ray((x - cx_) / fx_, (y - cy_) / fy_, 1.f);
  const Eigen::Vector3f A = R_ * ray;
  const Eigen::Vector3f p_far = A + d_min * t_;
  Eigen::Vector3f p_near = A + d_max * t_;
  if (p_far.z() <= 1e-4f) return res;
  if (p_near.z() <= 1e-4f) {
    // The near end is behind the frame camera: stop where the ray crosses z = small.
    const float d_cross = (1e-3f - A.z()) / t_.z();
    p_near = A + std::max(d_min, std::min(d_max, d_cross * 0.99f)) * t_;
    if (p_near.z() <= 1e-4f) return res;
  }
  float u0 = fx_ * p_far.x() / p_far.z() + cx_, v0 = fy_ * p_far.y() / p_far.z() + cy_;
  float u1 = fx_ * p_near.x() / p_near.z() + cx_, v1 = fy_ * p_near.y() / p_near.z() + cy_;
  float du = u1 - u0, dv = v1 - v0;
  float len = std::sqrt(du * du + dv * dv);
  if (!std::isfinite(len)) return res;
  float incx, incy;
  if (len < 1e-3f) {
    // Degenerate segment: use the direction of the line towards the near end.
    const Eigen::Vector3f p2 = A + (d_max + 1.f) * t_;
    incx = fx_ * p2.x() / p2.z() + cx_ - u0;
    incy = fy_ * p2.y() / p2.z() + cy_ - v0;
    const float n = std::sqrt(incx * incx + incy * incy);
    if (!(n > 1e-6f)) return res;
    incx /= n;
    incy /= n;
  } else {
    incx = du / len;
    incy = dv / len;
  }
  if (len > options_.max_search_px) {
    len = options_.max_search_px;
  }
  if (len < options_.min_search_px) {
    const float pad = 0.5f * (options_.min_search_px - len);
    u0 -= pad * incx;
    v0 -= pad * incy;
    len = options_.min_search_px;
  }
  // Five keyframe samples along the epipolar line, oriented like the frame's segment (the
  // same image direction: a surface patch moves between the views, it is not mirrored).
  if (lx * incx + ly * incy < 0.f) {
    lx = -lx;
    ly = -ly;
  }
  float ref[5];
  for (int k = 0; k < 5; ++k) {
    const float sx = x + (k - 2) * lx, sy = y + (k - 2) * ly;
    ref[k] = common::InterpolateBilinear(kf_.intensity.data(), w, sx, sy);
  }
  float grad_along = 0.f;
  for (int k = 0; k < 4; ++k) grad_along += (ref[k + 1] - ref[k]) * (ref[k + 1] - ref[k]);
  grad_along /= 4.f;
  // Include two samples before the start and after the end (the 5-sample window).
  const float start_u = u0 - 2.f * incx, start_v = v0 - 2.f * incy;
  const int steps = static_cast<int>(len) + 1;
  const float end_u = start_u + (steps + 3) * incx, end_v = start_v + (steps + 3) * incy;
  const int fw = frame_.width, fh = frame_.height;
  if (!common::InsideForInterpolation(start_u, start_v, fw, fh, 1.f) ||
      !common::InsideForInterpolation(end_u, end_v, fw, fh, 1.f)) {
    res.status = StereoStatus::kOutOfImage;
    return res;
  }
  // Slide the 5-sample window along the segment; samples enter one at a time.
  float win[5];
  for (int k = 0; k < 4; ++k)
    win[k + 1] = a_ * common::InterpolateBilinear(frame_.intensity.data(), fw,
                                                  start_u + k * incx, start_v + k * incy) + b_;
  float best = 1e30f, second = 1e30f;
  int best_i = -1, second_i = -1;
  float best_prev = 1e30f, best_next = 1e30f;
  float prev_err = 1e30f;
  bool best_just_found = false;
  for (int i = 0; i < steps; ++i) {
    for (int k = 0; k < 4; ++k) win[k] = win[k + 1];
    win[4] = a_ * common::InterpolateBilinear(frame_.intensity.data(), fw,
                                              start_u + (i + 4) * incx,
                                              start_v + (i + 4) * incy) + b_;
    float err = 0.f;
    for (int k = 0; k < 5; ++k) err += (win[k] - ref[k]) * (win[k] - ref[k]);
    if (best_just_found) {
      best_next = err;
      best_just_found = false;
    }
    if (err < best) {
      if (best_i >= 0 && i - best_i > 2) {
        second = best;
        second_i = best_i;
      }
      best = err;
      best_i = i;
      best_prev = prev_err;
      best_next = 1e30f;
      best_just_found = true;
    } else if (i - best_i > 2 && err < second) {
      second = err;
      second_i = i;
    }
    prev_err = err;
  }
  (void)second_i;
  if (best > options_.max_ssd) {
    res.status = StereoStatus::kBadMatch;
    return res;
  }
  if (second < 1e29f && best * options_.ambiguity_ratio > second) {
    res.status = StereoStatus::kAmbiguous;
    return res;
  }
  // Sub-pixel: parabola through the best error and its neighbours.
  float offset = 0.f;
  if (best_prev < 1e29f && best_next < 1e29f) {
    const float denom = best_prev - 2.f * best + best_next;
    if (denom > 1e-6f) offset = std::clamp(0.5f * (best_prev - best_next) / denom, -0.5f, 0.5f);
  }
  // Window centre of step i is sample i + 2 from the start, i.e. u0 + i * inc.
  const float mu = u0 + (best_i + offset) * incx, mv = v0 + (best_i + offset) * incy;
  const bool use_x = std::abs(incx) > std::abs(incy);
  const float d = InvDepthAt(A, mu, mv, use_x);
  const float d_next = InvDepthAt(A, mu + incx, mv + incy, use_x);
  if (!std::isfinite(d) || !std::isfinite(d_next) || d <= 0.f) {
    res.status = StereoStatus::kBadMatch;
    return res;
  }
  const float alpha = std::abs(d_next - d);  // inverse depth per pixel along the line
  const float geo = options_.sigma_epl_px * options_.sigma_epl_px * g2 / (epl_grad * epl_grad);
  const float photo =
      2.f * options_.sigma_intensity * options_.sigma_intensity / std::max(grad_along, 1.f);
  res.status = StereoStatus::kOk;
  res.inv_depth = d;
  res.variance = alpha * alpha * (geo + photo + 0.05f);
  return res;
}

}  // namespace dslam::enode
