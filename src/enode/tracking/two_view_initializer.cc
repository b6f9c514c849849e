#include "enode/tracking/two_view_initializer.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "common/core/logging.h"

namespace dslam::enode {
namespace {

// Reprojection of a point given by its reference ray and inverse depth into the second
// view: u = proj(R ray + rho t) (multiplied through by rho, so rho = 0 is a point at
// infinity).
struct SecondViewReprojection {
  SecondViewReprojection(const Eigen::Vector3d& ray, const Eigen::Vector2d& obs, double fx,
                         double fy, double cx, double cy)
      : ray_(ray), obs_(obs), fx_(fx), fy_(fy), cx_(cx), cy_(cy) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* rho, T* r) const {
    const T ray[3] = {T(ray_.x()), T(ray_.y()), T(ray_.z())};
    T p[3];
    ceres::QuaternionRotatePoint(q, ray, p);
    for (int i = 0; i < 3; ++i) p[i] += rho[0] * t[i];
    if (p[2] <= T(1e-9)) {
      r[0] = r[1] = T(0);
      return true;
    }
    r[0] = T(fx_) * p[0] / p[2] + T(cx_) - T(obs_.x());
    r[1] = T(fy_) * p[1] / p[2] + T(cy_) - T(obs_.y());
    return true;
  }
  Eigen::Vector3d ray_;
  Eigen::Vector2d obs_;
  double fx_, fy_, cx_, cy_;
};

// Two-view bundle adjustment: rotation, unit translation and one inverse depth per point,
// Huber loss. The essential-matrix pose alone confuses small rotations with translation
// direction when the parallax is a few degrees.
void RefineTwoView(const common::PinholeCamera& cam, const std::vector<Eigen::Vector3d>& rays,
                   const std::vector<Eigen::Vector2d>& obs, Eigen::Matrix3d* R,
                   Eigen::Vector3d* t, std::vector<double>* rho) {
  const Eigen::Quaterniond q0(*R);
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  double tt[3] = {t->x(), t->y(), t->z()};
  ceres::Problem problem;
  for (size_t i = 0; i < rays.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<SecondViewReprojection, 2, 4, 3, 1>(
        new SecondViewReprojection(rays[i], obs[i], cam.fx, cam.fy, cam.cx, cam.cy));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(1.0), q, tt, &(*rho)[i]);
    problem.SetParameterLowerBound(&(*rho)[i], 0, 0.0);
  }
  problem.SetManifold(q, new ceres::QuaternionManifold());
  problem.SetManifold(tt, new ceres::SphereManifold<3>());
  ceres::Solver::Options options;
  options.max_num_iterations = 30;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return;
  *R = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  *t = Eigen::Vector3d(tt[0], tt[1], tt[2]).normalized();
}

// Why a view did not start the map: its median parallax below the one needed.
std::string TooLittleParallax(const char* what, double parallax, double need) {
  std::ostringstream s;
  s << what << "median parallax " << parallax << " deg < " << need << " deg";
  return s.str();
}

}  // namespace

void TwoViewInitializer::Restart(int id, const cv::Mat& image) {
  reference_id_ = id;
  frames_since_reference_ = 0;
  candidate_.reset();
  cv::buildOpticalFlowPyramid(image, previous_, kFlowWindow, kFlowLevels, true);
  reference_points_.clear();
  cv::goodFeaturesToTrack(image, reference_points_, options_.max_corners, options_.corner_quality,
                          options_.corner_min_distance_px);
  current_points_ = reference_points_;
  reference_corners_ = reference_points_.size();
}

std::optional<TwoViewResult> TwoViewInitializer::AddFrame(int id, const cv::Mat& image) {
  if (reference_id_ < 0 || frames_since_reference_ >= options_.max_frames_per_reference ||
      static_cast<int>(current_points_.size()) < options_.min_inliers) {
    Restart(id, image);
    last_reason_ = "first frame of a new reference";
    return std::nullopt;
  }
  ++frames_since_reference_;
  // Track previous -> current, keep points that track back to where they started.
  std::vector<cv::Point2f> next, back;
  std::vector<uchar> ok_f, ok_b;
  std::vector<float> err;
  // The frame's pyramid (with derivatives) once, for both directions and the next frame.
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, kFlowWindow, kFlowLevels, true);
  cv::calcOpticalFlowPyrLK(previous_, pyramid, current_points_, next, ok_f, err, kFlowWindow,
                           kFlowLevels);
  cv::calcOpticalFlowPyrLK(pyramid, previous_, next, back, ok_b, err, kFlowWindow, kFlowLevels);
  std::vector<cv::Point2f> ref_kept, cur_kept;
  for (size_t i = 0; i < next.size(); ++i) {
    if (!ok_f[i] || !ok_b[i]) continue;
    const cv::Point2f d = back[i] - current_points_[i];
    if (d.dot(d) > 1.0f) continue;
    if (next[i].x < 0 || next[i].y < 0 || next[i].x > image.cols - 1 || next[i].y > image.rows - 1)
      continue;
    ref_kept.push_back(reference_points_[i]);
    cur_kept.push_back(next[i]);
  }
  reference_points_.swap(ref_kept);
  current_points_.swap(cur_kept);
  previous_ = std::move(pyramid);
  if (static_cast<int>(current_points_.size()) < options_.min_inliers) {
    last_reason_ = "too few tracked corners (" + std::to_string(current_points_.size()) + ")";
    return FromCandidate();
  }
  std::vector<float> flow;
  for (size_t i = 0; i < current_points_.size(); ++i)
    flow.push_back(static_cast<float>(cv::norm(current_points_[i] - reference_points_[i])));
  std::nth_element(flow.begin(), flow.begin() + flow.size() / 2, flow.end());
  const double median_flow = flow[flow.size() / 2];
  if (median_flow < options_.min_median_flow_px) {
    std::ostringstream s;
    s << "median optical flow " << median_flow << " px < " << options_.min_median_flow_px
      << " px";
    last_reason_ = s.str();
    return std::nullopt;
  }
  std::optional<TwoViewResult> res = TryTwoView(id);
  DSLAM_VLOG(1, "tracking") << "two-view: frame " << id << " against " << reference_id_ << ": "
                            << current_points_.size() << " corners tracked, median flow "
                            << median_flow << " px: " << last_reason_;
  return res;
}

std::optional<double> TwoViewInitializer::Triangulate(const Geometry& g,
                                                     std::vector<DepthSeed>* seeds) const {
  const Eigen::Matrix3d& Re = g.R;
  const Eigen::Vector3d& te = g.t;
  const Eigen::Vector3d centre2 = -(Re.transpose() * te);  // second camera in reference coords
  // Linear (midpoint-free) triangulation per inlier: least squares depth along the
  // reference ray so that the point projects onto the second image point.
  std::vector<double> angles;
  for (size_t i = 0; i < g.reference_points.size(); ++i) {
    if (!g.mask.at<uchar>(static_cast<int>(i))) continue;
    const Eigen::Vector3d r1 =
        camera_.Unproject({g.reference_points[i].x, g.reference_points[i].y});
    const Eigen::Vector3d r2 = camera_.Unproject({g.current_points[i].x, g.current_points[i].y});
    // Solve z1 * (R r1) + t = z2 * r2 for z1, z2 (least squares).
    Eigen::Matrix<double, 3, 2> A;
    A.col(0) = Re * r1;
    A.col(1) = -r2;
    const Eigen::Vector2d z = (A.transpose() * A).ldlt().solve(-A.transpose() * te);
    if (!(z(0) > 0 && z(1) > 0)) continue;
    const Eigen::Vector3d X = z(0) * r1;
    const Eigen::Vector3d X2 = Re * X + te;
    const Eigen::Vector2d reproj = camera_.Project(X2);
    const double err2 = (reproj - Eigen::Vector2d(g.current_points[i].x, g.current_points[i].y)).norm();
    if (err2 > options_.max_reprojection_px) continue;
    const double cos_a = X.normalized().dot((X - centre2).normalized());
    angles.push_back(std::acos(std::clamp(cos_a, -1.0, 1.0)) * 180.0 / M_PI);
    if (seeds)
      seeds->push_back({Eigen::Vector2f(g.reference_points[i].x, g.reference_points[i].y),
                        static_cast<float>(1.0 / z(0))});
  }
  if (static_cast<int>(angles.size()) < options_.min_inliers) return std::nullopt;
  std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
  return angles[angles.size() / 2];
}

std::optional<TwoViewResult> TwoViewInitializer::TryTwoView(int id) {
  const cv::Mat K = camera_.CvK();
  Geometry g;
  g.id = id;
  g.reference_points = reference_points_;
  g.current_points = current_points_;
  const cv::Mat E = cv::findEssentialMat(g.reference_points, g.current_points, K, cv::RANSAC,
                                         0.999, options_.ransac_threshold_px, g.mask);
  if (E.rows != 3 || E.cols != 3) {
    last_reason_ = "essential matrix estimation failed";
    return std::nullopt;
  }
  cv::Mat R, t;
  const int good = cv::recoverPose(E, g.reference_points, g.current_points, K, R, t, g.mask);
  if (good < options_.min_inliers) {
    last_reason_ = "too few essential-matrix inliers (" + std::to_string(good) + ")";
    return std::nullopt;
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) g.R(r, c) = R.at<double>(r, c);
    g.t(r) = t.at<double>(r);
  }
  g.t.normalize();
  const bool view_leaving = current_points_.size() <
                            options_.fallback_tracked_fraction * static_cast<double>(reference_corners_);
  const double need = view_leaving ? std::min(options_.min_parallax_deg, options_.fallback_parallax_deg)
                                   : options_.min_parallax_deg;
  const std::optional<double> rough = Triangulate(g, nullptr);
  if (rough) {
    best_parallax_deg_ = std::max(best_parallax_deg_, *rough);
    // This reference's best view so far, in case its corners are lost before `need`.
    if (*rough >= options_.last_chance_parallax_deg &&
        (!candidate_ || *rough > candidate_->parallax_deg)) {
      candidate_ = g;
      candidate_->parallax_deg = *rough;
    }
  }
  // The refinement moves the median parallax by up to a third of itself on short rendered
  // starts (a few percent on KITTI): a pose whose parallax is below half of what is needed
  // is not refined, and not taken (most frames of a start; the same start either way).
  if (options_.bundle_adjust && rough && *rough < kUnrefinedParallaxFraction * need) {
    last_reason_ = TooLittleParallax("before refinement: ", *rough, need);
    return std::nullopt;
  }
  return Solve(std::move(g), need);
}

std::optional<TwoViewResult> TwoViewInitializer::FromCandidate() {
  if (!candidate_) return std::nullopt;
  Geometry g = std::move(*candidate_);
  candidate_.reset();
  const std::string last = last_reason_;
  std::optional<TwoViewResult> res = Solve(std::move(g), options_.last_chance_parallax_deg);
  if (res) {
    std::ostringstream s;
    s << "initialised from frame " << res->second_id << ", the best view of a reference whose "
      << "corners are lost (" << res->median_parallax_deg << " deg; " << last << ")";
    last_reason_ = s.str();
    DSLAM_VLOG(1, "tracking") << "two-view: " << last_reason_;
  }
  return res;
}

std::optional<TwoViewResult> TwoViewInitializer::Solve(Geometry g, double need) {
  TwoViewResult res;
  if (options_.bundle_adjust) {
    // Initial inverse depths by least squares along the reference ray, then refine all.
    std::vector<Eigen::Vector3d> rays;
    std::vector<Eigen::Vector2d> obs;
    std::vector<double> rho;
    for (size_t i = 0; i < g.reference_points.size(); ++i) {
      if (!g.mask.at<uchar>(static_cast<int>(i))) continue;
      const Eigen::Vector3d r1 = camera_.Unproject({g.reference_points[i].x, g.reference_points[i].y});
      const Eigen::Vector3d r2 = camera_.Unproject({g.current_points[i].x, g.current_points[i].y});
      Eigen::Matrix<double, 3, 2> A;
      A.col(0) = g.R * r1;
      A.col(1) = -r2;
      const Eigen::Vector2d z = (A.transpose() * A).ldlt().solve(-A.transpose() * g.t);
      if (!(z(0) > 0)) continue;
      rays.push_back(r1);
      obs.emplace_back(g.current_points[i].x, g.current_points[i].y);
      rho.push_back(1.0 / z(0));
    }
    if (static_cast<int>(rays.size()) >= options_.min_inliers) RefineTwoView(camera_, rays, obs, &g.R, &g.t, &rho);
  }
  const std::optional<double> parallax = Triangulate(g, &res.seeds);
  if (!parallax) {
    last_reason_ = "too few triangulated inliers (" + std::to_string(res.seeds.size()) + ")";
    return std::nullopt;
  }
  res.median_parallax_deg = *parallax;
  best_parallax_deg_ = std::max(best_parallax_deg_, res.median_parallax_deg);
  if (res.median_parallax_deg < need) {
    last_reason_ = TooLittleParallax("", res.median_parallax_deg, need);
    return std::nullopt;
  }
  res.second_from_reference = common::Rigid3d(Eigen::Quaterniond(g.R), g.t);
  res.inliers = static_cast<int>(res.seeds.size());
  res.reference_id = reference_id_;
  res.second_id = g.id;
  last_reason_ = "initialised";
  return res;
}

}  // namespace dslam::enode
