#include "render/board.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgcodecs.hpp>

#include "common/camera/calibration_io.h"
#include "render/sensor.h"

namespace dslam::tools {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Radiance of the black squares, the white squares and margin, and the background.
constexpr float kBlack = 0.08f, kWhite = 0.85f, kGrey = 0.45f;
constexpr double kFitMarginPx = 4.0;

double Deg(double d) { return d * kPi / 180.0; }

// Distortion of normalised coordinates and its Jacobian (OpenCV's k1 k2 p1 p2 k3 model).
Eigen::Vector2d Distort(const common::PinholeCamera& c, const Eigen::Vector2d& n,
                        Eigen::Matrix2d* jacobian) {
  const double k1 = c.distortion[0], k2 = c.distortion[1], p1 = c.distortion[2],
               p2 = c.distortion[3], k3 = c.distortion[4];
  const double x = n.x(), y = n.y(), r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double d_radial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
  *jacobian << radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x,
      2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y,
      2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y,
      radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x;
  return c.Distort(n);
}

// The board's outline (outer edge of the margin) in the board plane, 16 points a side.
std::vector<Eigen::Vector3d> Outline(const ChessboardTarget& b) {
  const double x0 = -b.square_m - b.margin_m, x1 = b.cols * b.square_m + b.margin_m;
  const double y0 = -b.square_m - b.margin_m, y1 = b.rows * b.square_m + b.margin_m;
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 16; ++i) {
    const double f = i / 16.0;
    out.emplace_back(x0 + f * (x1 - x0), y0, 0);
    out.emplace_back(x1, y0 + f * (y1 - y0), 0);
    out.emplace_back(x1 - f * (x1 - x0), y1, 0);
    out.emplace_back(x0, y1 - f * (y1 - y0), 0);
  }
  return out;
}

bool Fits(const common::PinholeCamera& camera, const std::vector<Eigen::Vector3d>& outline,
          const common::Rigid3d& cam_from_board) {
  for (const Eigen::Vector3d& p_board : outline) {
    const Eigen::Vector3d p = cam_from_board * p_board;
    if (p.z() < 0.05) return false;
    const Eigen::Vector2d px = camera.ProjectDistorted(p);
    if (px.x() < kFitMarginPx || px.y() < kFitMarginPx ||
        px.x() > camera.width - 1 - kFitMarginPx || px.y() > camera.height - 1 - kFitMarginPx)
      return false;
  }
  return true;
}

std::string ViewName(int index) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "view_%02d.png", index);
  return buffer;
}

}  // namespace

common::Status ChessboardTarget::Check() const {
  if (cols < 2 || rows < 2) return common::Status::Error("board: needs at least 2x2 inner corners");
  if (!(square_m > 0) || !(margin_m >= 0))
    return common::Status::Error("board: square must be > 0 and margin >= 0");
  if (pattern && pattern->texels.empty()) return common::Status::Error("board: empty pattern");
  return common::Status::Ok();
}

long ChessboardTarget::Region(double x_m, double y_m) const {
  // Squares, then the margin's four strips and the background's four pieces around them:
  // each part is convex.
  const double x0 = -square_m, x1 = cols * square_m, y0 = -square_m, y1 = rows * square_m;
  if (x_m >= x0 && x_m < x1 && y_m >= y0 && y_m < y1) {
    if (pattern) return kPattern;
    const long a = static_cast<long>(std::floor(x_m / square_m)) + 1;
    const long b = static_cast<long>(std::floor(y_m / square_m)) + 1;
    return b * (cols + 1) + a;  // from the square at (-1, -1)
  }
  const double mx0 = x0 - margin_m, mx1 = x1 + margin_m, my0 = y0 - margin_m, my1 = y1 + margin_m;
  const bool in_margin = x_m >= mx0 && x_m < mx1 && y_m >= my0 && y_m < my1;
  const long first = in_margin ? kMargin : kBackground;
  const double left = in_margin ? x0 : mx0, right = in_margin ? x1 : mx1;
  if (x_m < left) return first;
  if (x_m >= right) return first - 1;
  return y_m < (in_margin ? y0 : my0) ? first - 2 : first - 3;
}

float ChessboardTarget::Radiance(double x_m, double y_m) const {
  const long region = Region(x_m, y_m);
  if (region >= 0) return ((region % (cols + 1) + region / (cols + 1)) & 1) == 0 ? kBlack : kWhite;
  if (region == kPattern) {
    const double texels_per_m = pattern->width() / ((cols + 1) * square_m);
    const float grey = pattern->Sample(static_cast<float>((x_m + square_m) * texels_per_m - 0.5),
                                       static_cast<float>((y_m + square_m) * texels_per_m - 0.5));
    return kBlack + (kWhite - kBlack) * grey;
  }
  return region > kBackground ? kWhite : kGrey;  // margin strips: kMargin .. kMargin - 3
}

common::PinholeCamera BoardCamera(int width, int height) {
  common::PinholeCamera c;
  c.width = width;
  c.height = height;
  const double scale = width / 640.0;
  c.fx = c.fy = 520.0 * scale;
  c.cx = 0.5 * (width - 1) + 7.0 * scale;
  c.cy = 0.5 * (height - 1) - 5.0 * scale;
  c.distortion = {-0.25, 0.08, 0.0012, -0.0008, 0.0};
  return c;
}

Eigen::Vector2d PixelToNormalised(const common::PinholeCamera& camera, const Eigen::Vector2d& px) {
  const Eigen::Vector2d distorted((px.x() - camera.cx) / camera.fx,
                                  (px.y() - camera.cy) / camera.fy);
  Eigen::Vector2d n = distorted;
  for (int i = 0; i < 50; ++i) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = Distort(camera, n, &jacobian) - distorted;
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    n -= step;
    if (step.norm() < 1e-12) break;
  }
  return n;
}

std::vector<common::Rigid3d> BoardPoses(const common::PinholeCamera& camera,
                                        const ChessboardTarget& board, int views, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // Board centre targets over a 5x4 grid reaching the image's edges and corners, visited in
  // a shuffled order.
  std::vector<Eigen::Vector2d> grid;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 5; ++i) grid.emplace_back(-1 + 0.5 * i, -1 + 2.0 * j / 3);
  std::shuffle(grid.begin(), grid.end(), rng);
  const std::vector<Eigen::Vector3d> outline = Outline(board);
  const Eigen::Vector3d centre_board(board.Centre().x(), board.Centre().y(), 0);
  std::vector<common::Rigid3d> poses;
  for (int k = 0; k < views; ++k) {
    const Eigen::Vector2d target = grid[k % grid.size()];
    const double tilt = Deg(20 + 25 * unit(rng));
    const double tilt_axis = Deg(137.5 * k + 30 * unit(rng));
    const double turn = Deg(-25 + 50 * unit(rng));
    double distance = 0.38 + 0.2 * unit(rng);
    Eigen::Vector2d offset = target + Eigen::Vector2d(unit(rng) - 0.5, unit(rng) - 0.5) * 0.2;
    const Eigen::Quaterniond rotation(
        Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(tilt_axis), std::sin(tilt_axis), 0)) *
        Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()));
    common::Rigid3d pose;
    // Start at the grid target; move towards the centre and away until the board fits.
    for (int attempt = 0;; ++attempt) {
      CHECK_LT(attempt, 200) << "board view " << k << " does not fit in the image";
      const Eigen::Vector2d px(camera.cx + offset.x() * 0.5 * camera.width,
                               camera.cy + offset.y() * 0.5 * camera.height);
      const Eigen::Vector2d n = PixelToNormalised(camera, px);
      const Eigen::Vector3d centre_cam = distance * Eigen::Vector3d(n.x(), n.y(), 1.0);
      pose = common::Rigid3d(rotation, centre_cam - (rotation * centre_board));
      if (Fits(camera, outline, pose)) break;
      offset *= 0.95;
      distance *= 1.01;
    }
    poses.push_back(pose);
  }
  return poses;
}

BoardRenderer::BoardRenderer(const common::PinholeCamera& camera, const ChessboardTarget& board,
                             int supersampling)
    : camera_(camera), board_(board), supersampling_(supersampling) {
  CHECK_GE(supersampling_, 1);
  corner_rays_.reserve(static_cast<size_t>(camera.width + 1) * (camera.height + 1));
  for (int v = 0; v <= camera.height; ++v)
    for (int u = 0; u <= camera.width; ++u)
      corner_rays_.push_back(PixelToNormalised(camera, {u - 0.5, v - 0.5}));
}

cv::Mat BoardRenderer::Render(const common::Rigid3d& cam_from_board) const {
  // A ray (x, y, 1) meets the board at (X, Y, 0) with (X, Y, 1) ~ M^-1 (x, y, 1), M = [r1 r2 t].
  Eigen::Matrix3d m;
  const Eigen::Matrix3d r = cam_from_board.rotation.toRotationMatrix();
  m << r.col(0), r.col(1), cam_from_board.translation;
  const Eigen::Matrix3d board_from_ray = m.inverse();
  const int w = camera_.width, h = camera_.height, stride = w + 1;
  std::vector<Eigen::Vector3d> q(corner_rays_.size());
  for (size_t i = 0; i < q.size(); ++i)
    q[i] = board_from_ray * Eigen::Vector3d(corner_rays_[i].x(), corner_rays_[i].y(), 1.0);
  // Board coordinates at the corners, and the part of the board each falls in.
  std::vector<long> region(q.size());
  for (size_t i = 0; i < q.size(); ++i)
    region[i] = q[i].z() > 0 ? board_.Region(q[i].x() / q[i].z(), q[i].y() / q[i].z())
                             : ChessboardTarget::kBackground - 4;  // behind the camera
  const int n = supersampling_;
  const float inv_samples = 1.0f / static_cast<float>(n * n);
  cv::Mat out(h, w, CV_32F);
  for (int v = 0; v < h; ++v) {
    float* row = out.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const size_t i00 = v * stride + u, i10 = i00 + 1, i01 = i00 + stride, i11 = i01 + 1;
      const Eigen::Vector3d &q00 = q[i00], &q10 = q[i10], &q01 = q[i01], &q11 = q[i11];
      const long r = region[i00];
      // A square (or the margin, or the background) is convex: a pixel whose four corners
      // are in the same one lies wholly inside it.
      if (r != ChessboardTarget::kPattern && r == region[i10] && r == region[i01] &&
          r == region[i11] && q00.z() > 0) {
        row[u] = board_.Radiance(q00.x() / q00.z(), q00.y() / q00.z());
        continue;
      }
      float sum = 0.0f;
      for (int b = 0; b < n; ++b) {
        const double fy = (b + 0.5) / n;
        const Eigen::Vector3d left = q00 + fy * (q01 - q00), right = q10 + fy * (q11 - q10);
        for (int a = 0; a < n; ++a) {
          const Eigen::Vector3d p = left + ((a + 0.5) / n) * (right - left);
          // p.z() = 1 / depth: rays that meet the plane behind the camera see background.
          sum += p.z() > 0 ? board_.Radiance(p.x() / p.z(), p.y() / p.z()) : kGrey;
        }
      }
      row[u] = sum * inv_samples;
    }
  }
  return out;
}

common::Status BoardViewsOptions::Check() const {
  if (out_dir.empty()) return common::Status::Error("--out is required");
  if (views < 1) return common::Status::Error("--board-views must be >= 1");
  if (width < 64 || height < 48) return common::Status::Error("image size too small");
  if (supersampling < 1) return common::Status::Error("supersampling must be >= 1");
  if (!(noise_sigma >= 0)) return common::Status::Error("--noise must be >= 0");
  return board.Check();
}

common::Result<common::PinholeCamera> WriteBoardViews(const BoardViewsOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) return common::Status::Error("cannot create " + options.out_dir + ": " + ec.message());
  const common::PinholeCamera camera = BoardCamera(options.width, options.height);
  const BoardRenderer renderer(camera, options.board, options.supersampling);
  SensorOptions sensor;
  sensor.noise_sigma = options.noise_sigma;
  const auto poses = BoardPoses(camera, options.board, options.views, options.seed);
  for (size_t i = 0; i < poses.size(); ++i) {
    const cv::Mat image = ApplySensor(renderer.Render(poses[i]), 0.0,
                                      options.seed * 7919u + static_cast<uint32_t>(i), sensor);
    const std::string path = options.out_dir + "/" + ViewName(static_cast<int>(i));
    if (!cv::imwrite(path, image)) return common::Status::Error("cannot write " + path);
  }
  DSLAM_RETURN_IF_ERROR(common::WriteOpenCvYaml(camera, options.out_dir + "/camera.yaml"));
  return camera;
}

}  // namespace dslam::tools
