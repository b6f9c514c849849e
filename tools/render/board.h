// Synthetic calibration views (dslam-render --board-views N): a flat chessboard seen by a
// camera with known intrinsics and radial-tangential distortion, rendered through the exact
// distortion model. A pixel is the mean of NxN samples (one, when its four corners fall in
// the same square: the board is uniform there); a sample's ray comes from inverting the
// distortion (Newton, to 1e-12) at the pixel corners and interpolating bilinearly inside the
// pixel (the inverse map is smooth: under 1e-3 px error at 640x480), then meets the board
// plane. The true camera goes to camera.yaml beside the PNGs.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/geometry/rigid3.h"
#include "render/texture.h"

namespace dslam::tools {

// Board frame: origin at the first inner corner, x along a row of inner corners, y down a
// column, z into the board (away from a camera that sees its face). Inner corner (i, j) is
// at (i * square_m, j * square_m, 0), the order cv::findChessboardCorners reports.
struct ChessboardTarget {
  int cols = 9;              // inner corners per row
  int rows = 6;              // inner corners per column
  double square_m = 0.025;   // side of a square
  double margin_m = 0.0125;  // white border around the squares (detectors need one)
  // Instead of the chess pattern, a picture over the squares' area (-square_m .. cols *
  // square_m, -square_m .. rows * square_m; texel (0, 0) at its top-left), e.g. a ChArUco
  // board drawn by OpenCV. Grey levels 0..1 map onto black..white.
  std::shared_ptr<const Texture> pattern;

  common::Status Check() const;
  Eigen::Vector2d Centre() const {  // of the inner corners, in the board plane
    return {0.5 * (cols - 1) * square_m, 0.5 * (rows - 1) * square_m};
  }
  // Radiance at a point of the board plane (outside the board: the background).
  float Radiance(double x_m, double y_m) const;
  // The part of the board a point is in, each convex and of one radiance: a square (its
  // index, >= 0), one of the margin's four strips (kMargin .. kMargin - 3) or one of four
  // pieces of the background around it (kBackground .. kBackground - 3); kPattern over a
  // picture (not uniform).
  static constexpr long kPattern = -1, kMargin = -2, kBackground = -6;
  long Region(double x_m, double y_m) const;
};

// The camera of the board views: fx = fy = 520 at 640x480 (scaled with the width), the
// principal point 7 px right and 5 px above the centre, k1 -0.25, k2 0.08, p1 0.0012,
// p2 -0.0008, k3 0.
common::PinholeCamera BoardCamera(int width = 640, int height = 480);

// Undistorted normalised coordinates (z = 1) of a pixel of `camera`: the distortion
// inverted by Newton's method to 1e-12.
Eigen::Vector2d PixelToNormalised(const common::PinholeCamera& camera, const Eigen::Vector2d& px);

// `views` board poses (cam_from_board), fixed by the seed: tilts of 20-45 degrees about
// axes turning from view to view, in-plane turns up to 25 degrees, 0.38-0.58 m away (more
// where it must, to fit), the board centred over a 5x4 grid of image positions out to the
// image's corners and pulled in just enough to fit (the whole board with its margin inside
// the image, 4 px clear).
std::vector<common::Rigid3d> BoardPoses(const common::PinholeCamera& camera,
                                        const ChessboardTarget& board, int views, uint32_t seed);

class BoardRenderer {
 public:
  // supersampling: samples per pixel side (>= 1).
  BoardRenderer(const common::PinholeCamera& camera, const ChessboardTarget& board,
                int supersampling);
  // CV_32F radiance in [0, 1].
  cv::Mat Render(const common::Rigid3d& cam_from_board) const;

 private:
  common::PinholeCamera camera_;
  ChessboardTarget board_;
  int supersampling_;
  // Undistorted normalised (x, y) at the pixel corners (u - 0.5, v - 0.5), (W+1) x (H+1).
  std::vector<Eigen::Vector2d> corner_rays_;
};

struct BoardViewsOptions {
  std::string out_dir;
  int views = 20;
  int width = 640;
  int height = 480;
  ChessboardTarget board;
  int supersampling = 4;
  double noise_sigma = 1.5;  // grey levels
  uint32_t seed = 1;

  common::Status Check() const;
};

// Writes out_dir/view_NN.png (8-bit grey with Gaussian noise) and out_dir/camera.yaml (the
// true calibration, OpenCV YAML). Returns the camera.
common::Result<common::PinholeCamera> WriteBoardViews(const BoardViewsOptions& options);

}  // namespace dslam::tools
