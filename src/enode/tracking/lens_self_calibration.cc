#include "enode/tracking/lens_self_calibration.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "common/core/logging.h"
#include "common/geometry/sim3.h"

namespace dslam::enode {
namespace {

const cv::Size kFlowWindow(21, 21);
constexpr int kFlowLevels = 3;

// Pixel of a camera-frame point through the pinhole with one radial term.
template <typename T>
void ProjectRadial(const T* p, double f_x, double f_y, double c_x, double c_y, const T& k1, T* uv) {
  const T xn = p[0] / p[2], yn = p[1] / p[2];
  const T s = T(1) + k1 * (xn * xn + yn * yn);
  uv[0] = T(f_x) * xn * s + T(c_x);
  uv[1] = T(f_y) * yn * s + T(c_y);
}

// A pose of the adjustment: angle-axis and translation of cam_from_world (world: the first
// posed frame). The point `x` in the camera's frame, and the camera's centre in the world.
template <typename T>
void ToCamera(const T* pose, const T* x, T* p) {
  ceres::AngleAxisRotatePoint(pose, x, p);
  p[0] += pose[3];
  p[1] += pose[4];
  p[2] += pose[5];
}
template <typename T>
void CentreOf(const T* pose, T* centre) {
  const T minus_aa[3] = {-pose[0], -pose[1], -pose[2]};
  const T minus_t[3] = {-pose[3], -pose[4], -pose[5]};
  ceres::AngleAxisRotatePoint(minus_aa, minus_t, centre);
}

struct Reprojection {
  Reprojection(const cv::Point2f& px, const common::PinholeCamera& c)
      : u(px.x), v(px.y), fx(c.fx), fy(c.fy), cx(c.cx), cy(c.cy) {}
  template <typename T>
  bool operator()(const T* k1, const T* pose, const T* point, T* r) const {
    T p[3];
    ToCamera(pose, point, p);
    if (!(p[2] > T(1e-6))) {
      r[0] = r[1] = T(0);
      return true;
    }
    T uv[2];
    ProjectRadial(p, fx, fy, cx, cy, k1[0], uv);
    r[0] = uv[0] - T(u);
    r[1] = uv[1] - T(v);
    return true;
  }
  double u, v, fx, fy, cx, cy;
};

// Holds the distance of a camera from the first one (the scale of the reconstruction).
struct DistanceGauge {
  explicit DistanceGauge(double d) : distance(d) {}
  template <typename T>
  bool operator()(const T* pose, T* r) const {
    T centre[3];
    CentreOf(pose, centre);
    r[0] = T(100) * (ceres::sqrt(centre[0] * centre[0] + centre[1] * centre[1] + centre[2] * centre[2]) -
                     T(distance));
    return true;
  }
  double distance;
};

struct PriorK1 {
  explicit PriorK1(double sigma) : inv_sigma(1.0 / sigma) {}
  template <typename T>
  bool operator()(const T* k1, T* r) const {
    r[0] = k1[0] * T(inv_sigma);
    return true;
  }
  double inv_sigma;
};

struct Pose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  bool known = false;
  Eigen::Vector3d Centre() const { return -rotation.transpose() * translation; }
};

double AngleDeg(const Eigen::Matrix3d& r) {
  return common::RotationAngle(Eigen::Quaterniond(r)) * 180.0 / M_PI;
}

Eigen::Vector3d Ray(const common::PinholeCamera& c, const cv::Point2f& px) {
  return Eigen::Vector3d((px.x - c.cx) / c.fx, (px.y - c.cy) / c.fy, 1.0);
}

// Midpoint triangulation of two rays (world frame); false when they do not meet in front of
// both cameras at the angle asked.
bool Triangulate(const Pose& a, const Eigen::Vector3d& ray_a, const Pose& b,
                 const Eigen::Vector3d& ray_b, double min_angle_deg, Eigen::Vector3d* point) {
  const Eigen::Vector3d da = (a.rotation.transpose() * ray_a).normalized();
  const Eigen::Vector3d db = (b.rotation.transpose() * ray_b).normalized();
  const double cosine = std::clamp(da.dot(db), -1.0, 1.0);
  if (std::acos(cosine) * 180.0 / M_PI < min_angle_deg) return false;
  const Eigen::Vector3d ca = a.Centre(), cb = b.Centre();
  // ca + s da = cb + t db in least squares.
  Eigen::Matrix<double, 3, 2> m;
  m << da, -db;
  const Eigen::Vector2d st = (m.transpose() * m).ldlt().solve(m.transpose() * (cb - ca));
  if (!(st(0) > 0.0 && st(1) > 0.0)) return false;
  *point = 0.5 * (ca + st(0) * da + cb + st(1) * db);
  return (a.rotation * *point + a.translation).z() > 0.0 && (b.rotation * *point + b.translation).z() > 0.0;
}

}  // namespace

common::Status LensSelfCalibrationOptions::Check() const {
  if (max_frames < 3) return common::Status::Error("lens self-calibration: max_frames must be >= 3");
  if (!(enough_rotation_deg > 0.0 && min_rotation_deg >= 0.0 && min_rotation_deg <= enough_rotation_deg))
    return common::Status::Error("lens self-calibration: the turn it needs (enode --lens-min-turn) must be >= 0 "
                                 "and <= " + std::to_string(std::lround(enough_rotation_deg)) +
                                 " deg, the turn after which it stops reading");
  if (corners < 50 || !(corner_spacing_px > 0.0) || !(max_forward_backward_px > 0.0))
    return common::Status::Error("lens self-calibration: bad corner tracking settings");
  if (!(start_displacement_px > 0.0) || !(min_triangulation_deg > 0.0) || min_points < 20)
    return common::Status::Error("lens self-calibration: bad reconstruction settings");
  if (!(prior_sigma > 0.0) || !(min_abs_k1 >= 0.0) || !(max_abs_k1 > min_abs_k1) || max_iterations < 1)
    return common::Status::Error("lens self-calibration: bad adjustment settings");
  return common::Status::Ok();
}

LensSelfCalibration::LensSelfCalibration(const common::PinholeCamera& camera,
                                         LensSelfCalibrationOptions options)
    : camera_(camera), options_(options) {
  CHECK(options_.Check().ok()) << options_.Check().message();
}

void LensSelfCalibration::Detect(const cv::Mat& image, int frame, std::vector<Track>* tracks,
                                 std::vector<int>* active) const {
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(255));
  const int radius = static_cast<int>(std::lround(options_.corner_spacing_px));
  for (int t : *active) cv::circle(mask, (*tracks)[t].pixels.back(), radius, cv::Scalar(0), -1);
  std::vector<cv::Point2f> corners;
  const int wanted = options_.corners - static_cast<int>(active->size());
  if (wanted <= 0) return;
  cv::goodFeaturesToTrack(image, corners, wanted, 0.01, options_.corner_spacing_px, mask);
  for (const cv::Point2f& c : corners) {
    tracks->push_back({{frame}, {c}});
    active->push_back(static_cast<int>(tracks->size()) - 1);
  }
}

std::vector<LensSelfCalibration::Track> LensSelfCalibration::TrackCorners() const {
  std::vector<Track> tracks;
  std::vector<int> active;  // tracks seen in the frame before
  // Each frame's pyramid (with derivatives) once, for both directions of both its pairs.
  std::vector<cv::Mat> previous, pyramid;
  for (int f = 0; f < frames_; ++f) {
    const cv::Mat& image = images_[f];
    pyramid.clear();
    cv::buildOpticalFlowPyramid(image, pyramid, kFlowWindow, kFlowLevels, true);
    if (f > 0 && !active.empty()) {
      std::vector<cv::Point2f> from, to, back;
      for (int t : active) from.push_back(tracks[t].pixels.back());
      std::vector<uchar> ok_f, ok_b;
      std::vector<float> err;
      cv::calcOpticalFlowPyrLK(previous, pyramid, from, to, ok_f, err, kFlowWindow, kFlowLevels);
      cv::calcOpticalFlowPyrLK(pyramid, previous, to, back, ok_b, err, kFlowWindow, kFlowLevels);
      std::vector<int> still;
      const float border = 8.f;
      for (size_t i = 0; i < active.size(); ++i) {
        const cv::Point2f& p = to[i];
        if (!ok_f[i] || !ok_b[i] || cv::norm(back[i] - from[i]) > options_.max_forward_backward_px)
          continue;
        if (p.x < border || p.y < border || p.x >= image.cols - border || p.y >= image.rows - border)
          continue;
        tracks[active[i]].frames.push_back(f);
        tracks[active[i]].pixels.push_back(p);
        still.push_back(active[i]);
      }
      active = std::move(still);
    }
    if (static_cast<int>(active.size()) < options_.corners * 7 / 10) Detect(image, f, &tracks, &active);
    previous.swap(pyramid);
  }
  return tracks;
}

common::Status LensSelfCalibration::Add(const cv::Mat& image) {
  if (image.type() != CV_8UC1 || image.cols != camera_.width || image.rows != camera_.height)
    return common::Status::Error("lens self-calibration: frame " + std::to_string(frames_) + " is not " +
                                 std::to_string(camera_.width) + "x" + std::to_string(camera_.height) +
                                 " 8-bit grey");
  // How far the camera turned since the frame before, for Done() and Solve(): the global
  // shift of the image (phase correlation of small copies) as an angle. A turn shifts the
  // whole image; forward motion spreads it out around no shift. Solve() measures the turn
  // itself on its poses.
  const double scale = std::min(1.0, 160.0 / image.cols);
  cv::Mat small;
  cv::resize(image, small, cv::Size(), scale, scale, cv::INTER_AREA);
  small.convertTo(small, CV_32F);
  double turn = 0.0;
  if (!previous_small_.empty()) {
    if (hanning_.empty()) cv::createHanningWindow(hanning_, small.size(), CV_32F);
    const cv::Point2d shift = cv::phaseCorrelate(previous_small_, small, hanning_);
    turn = std::atan(std::hypot(shift.x / scale / camera_.fx, shift.y / scale / camera_.fy)) * 180.0 / M_PI;
  }
  previous_small_ = small;
  turn_deg_ += turn;
  images_.push_back(image.clone());
  ++frames_;
  return common::Status::Ok();
}

bool LensSelfCalibration::Done() const {
  return frames_ >= options_.max_frames || turn_deg_ >= options_.enough_rotation_deg;
}

LensSelfCalibrationResult LensSelfCalibration::Solve() const {
  LensSelfCalibrationResult result;
  result.frames = frames_;
  const cv::Mat k = camera_.CvK();
  cv::theRNG().state = 0x5eed;
  // The frames read, from the first: a replay that turns only later is not calibrated (a
  // window of later frames was tried: on a rendered turn its reconstructions gave k1 0.02-0.04
  // off, docs/enode.md).
  if (turn_deg_ < options_.min_rotation_deg) {
    std::ostringstream m;
    m << "the camera turned about " << turn_deg_ << " deg over the " << frames_
      << " frames read (at least " << options_.min_rotation_deg << " needed to see the lens)";
    result.message = m.str();
    return result;
  }
  const std::vector<Track> tracks = TrackCorners();
  // Per frame, its observations: (track, pixel).
  std::vector<std::vector<std::pair<int, cv::Point2f>>> seen(frames_);
  for (int t = 0; t < static_cast<int>(tracks.size()); ++t)
    for (size_t i = 0; i < tracks[t].frames.size(); ++i)
      seen[tracks[t].frames[i]].push_back({t, tracks[t].pixels[i]});

  // Two-view start: the first frame whose corners shared with a reference frame moved far
  // enough, the reference the first frame whose corners last that long (fast motion loses
  // the first frame's corners before they move far enough to triangulate).
  std::vector<Pose> poses(frames_);
  std::vector<Eigen::Vector3d> points(tracks.size());
  std::vector<bool> has_point(tracks.size(), false);
  auto pixel_at = [&](int t, int frame, cv::Point2f* px) {  // tracks have no gaps
    const Track& tr = tracks[t];
    const int i = frame - tr.frames.front();
    if (i < 0 || i >= static_cast<int>(tr.frames.size())) return false;
    *px = tr.pixels[i];
    return true;
  };
  int ref = 0, start = -1;
  for (; ref < frames_ / 2 && start < 0; ++ref) {
    poses[ref].known = true;
    for (int f = ref + 1; f < frames_ && start < 0; ++f) {
      std::vector<cv::Point2f> a, b;
      std::vector<int> ids;
      for (const auto& [t, px] : seen[f]) {
        cv::Point2f at_ref;
        if (!pixel_at(t, ref, &at_ref)) continue;
        a.push_back(at_ref);
        b.push_back(px);
        ids.push_back(t);
      }
      if (a.size() < 50) break;  // the reference's corners are gone before the camera moved enough
      std::vector<double> moved;
      for (size_t i = 0; i < a.size(); ++i) moved.push_back(cv::norm(a[i] - b[i]));
      std::nth_element(moved.begin(), moved.begin() + moved.size() / 2, moved.end());
      if (moved[moved.size() / 2] < options_.start_displacement_px) continue;
      cv::Mat inliers;
      const cv::Mat e = cv::findEssentialMat(a, b, k, cv::RANSAC, 0.999, 1.0, inliers);
      if (e.rows != 3 || e.cols != 3) continue;
      cv::Mat r, tr;
      cv::recoverPose(e, a, b, k, r, tr, inliers);
      Pose p;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) p.rotation(i, j) = r.at<double>(i, j);
        p.translation(i) = tr.at<double>(i);
      }
      p.known = true;
      int made = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        if (!inliers.at<uchar>(static_cast<int>(i))) continue;
        Eigen::Vector3d x;
        if (!Triangulate(poses[ref], Ray(camera_, a[i]), p, Ray(camera_, b[i]),
                         options_.min_triangulation_deg, &x))
          continue;
        points[ids[i]] = x;
        has_point[ids[i]] = true;
        ++made;
      }
      if (made < 40) {
        std::fill(has_point.begin(), has_point.end(), false);
        continue;
      }
      poses[f] = p;
      start = f;
    }
    if (start < 0) poses[ref].known = false;
  }
  if (start < 0) {
    result.message = "no two-view start: the camera did not move enough over " +
                     std::to_string(frames_) + " frames";
    return result;
  }
  --ref;  // the loop stepped past it

  // Every other frame by PnP on the points so far, in order; after each, the tracks it sees
  // without a point are triangulated against their earliest posed observation.
  auto triangulate_from = [&](int f) {
    for (const auto& [t, px] : seen[f]) {
      if (has_point[t]) continue;
      const Track& tr = tracks[t];
      for (size_t i = 0; i < tr.frames.size(); ++i) {
        const int g = tr.frames[i];
        if (g == f || !poses[g].known) continue;
        Eigen::Vector3d x;
        if (Triangulate(poses[g], Ray(camera_, tr.pixels[i]), poses[f], Ray(camera_, px),
                        options_.min_triangulation_deg, &x)) {
          points[t] = x;
          has_point[t] = true;
        }
        break;
      }
    }
  };
  for (int f = ref + 1; f < frames_; ++f) {
    if (f == start) continue;
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image;
    for (const auto& [t, px] : seen[f]) {
      if (!has_point[t]) continue;
      object.emplace_back(static_cast<float>(points[t].x()), static_cast<float>(points[t].y()),
                          static_cast<float>(points[t].z()));
      image.push_back(px);
    }
    if (object.size() < 20) break;  // the reconstruction lost the view: stop here
    int g = f - 1;
    while (!poses[g].known) --g;
    const Pose& guess = poses[g];
    cv::Mat rvec, tvec, r;
    cv::Mat rm(3, 3, CV_64F), tv(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) rm.at<double>(i, j) = guess.rotation(i, j);
      tv.at<double>(i) = guess.translation(i);
    }
    cv::Rodrigues(rm, rvec);
    tvec = tv;
    std::vector<int> inliers;
    if (!cv::solvePnPRansac(object, image, k, cv::noArray(), rvec, tvec, true, 100, 2.0f, 0.99,
                            inliers, cv::SOLVEPNP_ITERATIVE) ||
        inliers.size() < 15)
      break;
    cv::Rodrigues(rvec, r);
    Pose p;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) p.rotation(i, j) = r.at<double>(i, j);
      p.translation(i) = tvec.at<double>(i);
    }
    // A pose far from the last one (PnP's other solution) is left out, not followed.
    const double step = (p.Centre() - guess.Centre()).norm();
    const double last_step = g > ref && poses[g - 1].known ? (guess.Centre() - poses[g - 1].Centre()).norm() : 0.0;
    if (AngleDeg(p.rotation * guess.rotation.transpose()) > 10.0 * (f - g) ||
        (last_step > 0.0 && step > 5.0 * (f - g) * last_step))
      continue;
    p.known = true;
    poses[f] = p;
    triangulate_from(f);
  }
  int last = 0;
  for (int f = 0; f < frames_; ++f)
    if (poses[f].known) last = f;
  result.rotation_deg = 0.0;
  for (int f = 0; f < frames_; ++f)
    if (poses[f].known) result.rotation_deg = std::max(result.rotation_deg, AngleDeg(poses[f].rotation));
  if (result.rotation_deg < options_.min_rotation_deg) {
    std::ostringstream s;
    s << "the camera turned " << result.rotation_deg << " deg over the reconstruction (at least "
      << options_.min_rotation_deg << " needed to see the lens)";
    result.message = s.str();
    return result;
  }

  // The adjustment: every posed frame but the first, every point, k1 with its prior.
  std::vector<std::array<double, 6>> pose_params(frames_);
  for (int f = 0; f < frames_; ++f) {
    if (!poses[f].known) continue;
    const Eigen::AngleAxisd aa(poses[f].rotation);
    const Eigen::Vector3d w = aa.angle() * aa.axis();
    pose_params[f] = {w.x(), w.y(), w.z(), poses[f].translation.x(), poses[f].translation.y(),
                      poses[f].translation.z()};
  }
  std::vector<std::array<double, 3>> point_params(tracks.size());
  int used_points = 0, observations = 0;
  for (size_t t = 0; t < tracks.size(); ++t)
    if (has_point[t]) point_params[t] = {points[t].x(), points[t].y(), points[t].z()};
  // Observations in the adjustment: those of posed frames, less what prune() drops.
  std::vector<std::vector<char>> use(tracks.size());
  for (size_t t = 0; t < tracks.size(); ++t) {
    use[t].assign(tracks[t].frames.size(), 0);
    if (!has_point[t]) continue;
    for (size_t i = 0; i < tracks[t].frames.size(); ++i) use[t][i] = poses[tracks[t].frames[i]].known;
  }
  auto usable = [&](size_t t) {
    return has_point[t] && std::count(use[t].begin(), use[t].end(), 1) >= 3;
  };
  auto solve = [&](bool free_k1, double* k1, double* cost) {
    ceres::Problem problem;
    used_points = observations = 0;
    problem.AddParameterBlock(k1, 1);
    for (size_t t = 0; t < tracks.size(); ++t) {
      if (!usable(t)) continue;
      ++used_points;
      for (size_t i = 0; i < tracks[t].frames.size(); ++i) {
        if (!use[t][i]) continue;
        const int f = tracks[t].frames[i];
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Reprojection, 2, 1, 6, 3>(
                                     new Reprojection(tracks[t].pixels[i], camera_)),
                                 new ceres::HuberLoss(1.0), k1, pose_params[f].data(),
                                 point_params[t].data());
        ++observations;
      }
    }
    if (problem.HasParameterBlock(pose_params[ref].data()))
      problem.SetParameterBlockConstant(pose_params[ref].data());
    if (problem.HasParameterBlock(pose_params[last].data()))
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DistanceGauge, 1, 6>(
                                   new DistanceGauge(poses[last].Centre().norm())),
                               nullptr, pose_params[last].data());
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorK1, 1, 1>(new PriorK1(options_.prior_sigma)),
                             nullptr, k1);
    if (!free_k1) problem.SetParameterBlockConstant(k1);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;  // a few dozen frames
    so.max_num_iterations = options_.max_iterations;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    *cost = summary.final_cost;
    return summary.IsSolutionUsable();
  };
  // Drops the observations farther than `max_px` from their projection (or behind the camera).
  auto prune = [&](double k1, double max_px) {
    for (size_t t = 0; t < tracks.size(); ++t) {
      if (!has_point[t]) continue;
      for (size_t i = 0; i < tracks[t].frames.size(); ++i) {
        if (!use[t][i]) continue;
        double r[2];
        const Reprojection e(tracks[t].pixels[i], camera_);
        const double* pose = pose_params[tracks[t].frames[i]].data();
        double p[3];
        ToCamera(pose, point_params[t].data(), p);
        if (!(p[2] > 1e-6)) {
          use[t][i] = 0;
          continue;
        }
        e(&k1, pose, point_params[t].data(), r);
        if (r[0] * r[0] + r[1] * r[1] > max_px * max_px) use[t][i] = 0;
      }
    }
  };
  // A robust start with k1 held at 0, then k1 free twice, each time without the
  // observations the solution before leaves farther than 3 and then 2 pixels.
  double k1 = 0.0;
  double cost = 0.0;
  bool ok = solve(false, &k1, &cost);
  if (ok) {
    prune(k1, 3.0);
    ok = solve(true, &k1, &cost);
  }
  if (ok) {
    prune(k1, 2.0);
    ok = solve(true, &k1, &cost);
  }
  if (!ok) {
    result.message = "the bundle adjustment failed";
    return result;
  }
  result.points = used_points;
  {  // the median angle at which each point's first and last rays meet
    std::vector<double> angles;
    for (size_t t = 0; t < tracks.size(); ++t) {
      if (!usable(t)) continue;
      int a = -1, b = -1;
      for (size_t i = 0; i < tracks[t].frames.size(); ++i)
        if (use[t][i]) (a < 0 ? a : b) = static_cast<int>(i);
      if (b < 0) continue;
      const Eigen::Vector3d x(point_params[t][0], point_params[t][1], point_params[t][2]);
      auto centre = [&](int f) {
        Eigen::Vector3d c;
        CentreOf(pose_params[f].data(), c.data());
        return c;
      };
      const Eigen::Vector3d da = (x - centre(tracks[t].frames[a])).normalized();
      const Eigen::Vector3d db = (x - centre(tracks[t].frames[b])).normalized();
      angles.push_back(std::acos(std::clamp(da.dot(db), -1.0, 1.0)) * 180.0 / M_PI);
    }
    if (!angles.empty()) {
      std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
      result.median_parallax_deg = angles[angles.size() / 2];
    }
  }
  result.observations = observations;
  if (used_points < options_.min_points) {
    result.message = "too few points (" + std::to_string(used_points) + ")";
    return result;
  }
  result.estimated = true;
  result.k1 = k1;
  std::ostringstream s;
  s << "k1 " << k1 << " from " << used_points << " points in frames " << ref << "-" << last << " of the "
    << frames_ << " read, turning " << result.rotation_deg << " deg (" << observations
    << " observations, robust cost " << cost << " px^2, median parallax "
    << result.median_parallax_deg << " deg)";
  if (std::abs(k1) < options_.min_abs_k1) {
    s << ": below " << options_.min_abs_k1 << ", not applied";
  } else if (std::abs(k1) > options_.max_abs_k1) {
    s << ": beyond " << options_.max_abs_k1 << ", not trusted";
  } else {
    result.applied = true;
    s << ": applied";
  }
  result.message = s.str();
  return result;
}

common::PinholeCamera WithRadialCorrection(const common::PinholeCamera& camera, double k1) {
  common::PinholeCamera c = camera;
  c.distortion[0] += k1;
  return c;
}

}  // namespace dslam::enode
