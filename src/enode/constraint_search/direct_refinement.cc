#include "enode/constraint_search/direct_refinement.h"

#include <algorithm>
#include <cmath>

#include "common/core/logging.h"
#include "common/image/image_pyramid.h"
#include "enode/tracking/tracking_reference.h"

namespace dslam::enode {

std::optional<DirectRefinement> RefineConstraintDirect(const common::Keyframe& from,
                                                       const common::Keyframe& to,
                                                       const common::Sim3d& from_from_to,
                                                       const DirectRefinementOptions& options) {
  const cv::Size size(to.camera.width, to.camera.height);
  if (to.image.size() != size || to.inv_depth.size() != size || to.variance.size() != size ||
      from.image.size() != size || to.inv_depth.type() != CV_32FC1 ||
      to.variance.type() != CV_32FC1 || !(from_from_to.scale > 0.0))
    return std::nullopt;
  const int levels = std::min(5, options.tracker.coarsest_level + 1);
  const common::ImagePyramid to_pyramid(to.image, levels);
  const common::ImagePyramid from_pyramid(from.image, levels);
  std::vector<float> d(to.inv_depth.begin<float>(), to.inv_depth.end<float>());
  std::vector<float> v(to.variance.begin<float>(), to.variance.end<float>());
  const TrackingReferencePtr ref = BuildTrackingReference(
      to.id, common::Sim3d(), to.camera, to_pyramid, d, v, options.max_points_per_level);
  // In `to`'s units the `from` camera is rigid: x_from / s = R x_to + t / s.
  const double s = from_from_to.scale;
  const common::Rigid3d guess(from_from_to.rotation, from_from_to.translation / s);
  DirectTracker tracker(options.tracker);
  const TrackResult r = tracker.Track(*ref, from_pyramid, guess, 1.f, 0.f);
  if (r.lost || r.good_fraction < options.min_good_fraction) return std::nullopt;
  DirectRefinement out;
  out.correction =
      (r.frame_from_kf.Inverse().translation - guess.Inverse().translation).norm();
  if (out.correction > options.max_correction) return std::nullopt;
  // The scale from the two depth maps: every confident `to` point moved into the `from`
  // camera (in `to` units) against `from`'s own inverse depth at the pixel it lands on.
  double scale = s;
  std::vector<double> log_ratio;
  const common::PinholeCamera& cam = to.camera;
  const int w = cam.width, h = cam.height;
  for (int y = 0; y < h; y += 2) {
    const float* dt = to.inv_depth.ptr<float>(y);
    const float* vt = to.variance.ptr<float>(y);
    for (int x = 0; x < w; x += 2) {
      if (!(dt[x] > 0.f) || !(vt[x] < options.max_relative_variance * dt[x] * dt[x])) continue;
      const Eigen::Vector3d p_to = cam.Unproject(Eigen::Vector2d(x, y)) / dt[x];
      const Eigen::Vector3d p_from = r.frame_from_kf * p_to;
      if (p_from.z() <= 1e-6) continue;
      const Eigen::Vector2d px = cam.Project(p_from);
      const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
      if (u < 0 || v < 0 || u >= w || v >= h) continue;
      const float df = from.inv_depth.at<float>(v, u), vf = from.variance.at<float>(v, u);
      if (!(df > 0.f) || !(vf < options.max_relative_variance * df * df)) continue;
      // x_from (from units) = scale * x (to units): depth_from = scale * z.
      log_ratio.push_back(std::log(1.0 / (df * p_from.z())));
    }
  }
  double scale_information = 0.0;
  if (static_cast<int>(log_ratio.size()) >= options.min_scale_pixels) {
    std::vector<double> sorted = log_ratio;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (double& l : sorted) l = std::abs(l - median);
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double sigma = std::max(1.4826 * sorted[sorted.size() / 2], 1e-3);
    if (std::abs(median - std::log(s)) < options.max_log_scale_correction) {
      scale = std::exp(median);
      // Neighbouring depth pixels are strongly correlated: count them as a few hundred.
      scale_information = std::min<double>(log_ratio.size(), options.scale_effective_pixels) /
                          (sigma * sigma);
    }
  }
  out.from_from_to =
      common::Sim3d(r.frame_from_kf.rotation, scale * r.frame_from_kf.translation, scale);
  out.scale_information = scale_information;
  out.scale_pixels = static_cast<int>(log_ratio.size());
  out.information = 0.5 * (r.information + r.information.transpose());  // exact symmetry
  out.good_fraction = r.good_fraction;
  return out;
}

}  // namespace dslam::enode
