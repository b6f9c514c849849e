// Calibration boards (dslam-calibrate, docs/calibration.md): what the board is, finding it
// in a grey image (chessboard: cv::findChessboardCorners, cv::findChessboardCornersSB when
// that fails, then cv::cornerSubPix; ChArUco: OpenCV's aruco contrib module) and drawing
// what was found.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::tools {

enum class BoardType { kChessboard, kCharuco };

// A chessboard's frame: origin at the first inner corner, x along a row, y down a column;
// inner corner (i, j) at (i, j) * square_m. A ChArUco board uses OpenCV's frame for it.
struct BoardSpec {
  BoardType type = BoardType::kChessboard;
  int cols = 9;             // inner corners per row (ChArUco: squares per row minus 1)
  int rows = 6;             // inner corners per column (ChArUco: squares per column minus 1)
  double square_m = 0.025;  // side of a square
  double marker_m = 0.0;    // ChArUco only: side of a marker (0 = 0.75 of the square)
  std::string dictionary = "DICT_4X4_50";  // ChArUco only

  common::Status Check() const;
  int NumCorners() const { return cols * rows; }
};

// Whether this build has the ChArUco detector (OpenCV's aruco contrib module).
bool CharucoAvailable();

// A board found in one image: corners (sub-pixel, pixel centres at integers) with their
// board coordinates, in the same order.
struct BoardView {
  std::string name;  // image file name or "view_NN"
  cv::Mat image;     // the grey image (shared): Calibrate refines the corners in it
  cv::Size image_size;
  std::vector<cv::Point2f> image_points;
  std::vector<cv::Point3f> board_points;
  // How far from a corner, in squares along both axes, the board shows nothing but the two
  // edges crossing there: 0.5 on a chessboard, (square - marker) / 2 on ChArUco. Corner
  // refinement windows stay inside it.
  double corner_clearance = 0.5;
};

struct DetectOptions {
  // Least corners a ChArUco view needs (a chessboard view needs all of them).
  int min_charuco_corners = 12;
};

// The board in a grey image, or nullopt when it is not (completely, for a chessboard) seen.
std::optional<BoardView> DetectBoard(const cv::Mat& grey, const BoardSpec& board,
                                     const DetectOptions& options = {});

// cv::cornerSubPix (window half-size half_window) on the image smoothed by a Gaussian of
// sigma 1 px: on rendered boards facing the camera the mean corner error falls from 0.039
// to 0.014 px (anti-aliased edges sampled by pixels are not point-symmetric about a corner).
void RefineCorners(const cv::Mat& grey, int half_window, std::vector<cv::Point2f>* corners);

// A printable picture of the board: (cols + 1) x (rows + 1) squares of px_per_square pixels
// (the first one black), a white margin of margin_px around them; ChArUco: OpenCV's drawing.
cv::Mat DrawBoard(const BoardSpec& board, int px_per_square, int margin_px);

// The image in colour with the detected corners drawn (OpenCV's coloured rows), or a red
// "board not found" when view is null.
cv::Mat DrawDetection(const cv::Mat& grey, const BoardSpec& board, const BoardView* view);

}  // namespace dslam::tools
