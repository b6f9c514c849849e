#include "calibrate/board_detection.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#ifdef DSLAM_HAVE_ARUCO
#include <opencv2/aruco/charuco.hpp>
#endif

namespace dslam::tools {
namespace {

using common::Status;

// OpenCV's predefined dictionaries by name.
const std::map<std::string, int>& Dictionaries() {
  static const std::map<std::string, int> names = {
      {"DICT_4X4_50", 0},         {"DICT_4X4_100", 1},  {"DICT_4X4_250", 2},  {"DICT_4X4_1000", 3},
      {"DICT_5X5_50", 4},         {"DICT_5X5_100", 5},  {"DICT_5X5_250", 6},  {"DICT_5X5_1000", 7},
      {"DICT_6X6_50", 8},         {"DICT_6X6_100", 9},  {"DICT_6X6_250", 10}, {"DICT_6X6_1000", 11},
      {"DICT_7X7_50", 12},        {"DICT_7X7_100", 13}, {"DICT_7X7_250", 14}, {"DICT_7X7_1000", 15},
      {"DICT_ARUCO_ORIGINAL", 16}};
  return names;
}
// Markers a dictionary holds: the number at the end of its name (ARUCO_ORIGINAL: 1024).
int DictionarySize(const std::string& name) {
  if (name == "DICT_ARUCO_ORIGINAL") return 1024;
  return std::stoi(name.substr(name.rfind('_') + 1));
}

// The smallest image distance between two corners one square apart on the board.
double CornerSpacingPx(const BoardView& view, double square_m) {
  double spacing = 1e9;
  for (size_t i = 0; i < view.board_points.size(); ++i)
    for (size_t j = i + 1; j < view.board_points.size(); ++j)
      if (std::abs(cv::norm(view.board_points[i] - view.board_points[j]) - square_m) <
          0.01 * square_m)
        spacing = std::min(spacing, cv::norm(view.image_points[i] - view.image_points[j]));
  return spacing;
}

// cornerSubPix's window (half-size, 2..11 px) stays inside the corner's clearance: a window
// reaching another edge (the next corner, a ChArUco marker) pulls the estimate towards it.
void RefineInImage(const cv::Mat& grey, double square_m, BoardView* view) {
  const double clearance = std::min(0.4, view->corner_clearance);
  const int half =
      std::clamp(static_cast<int>(clearance * CornerSpacingPx(*view, square_m)), 2, 11);
  RefineCorners(grey, half, &view->image_points);
}

std::optional<BoardView> DetectChessboard(const cv::Mat& grey, const BoardSpec& board) {
  const cv::Size pattern(board.cols, board.rows);
  std::vector<cv::Point2f> corners;
  bool found = cv::findChessboardCorners(
      grey, pattern, corners,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!found) {
    corners.clear();
    found = cv::findChessboardCornersSB(grey, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  }
  if (!found || static_cast<int>(corners.size()) != board.NumCorners()) return std::nullopt;
  BoardView view;
  view.image = grey;
  view.image_size = grey.size();
  view.image_points = corners;
  for (int j = 0; j < board.rows; ++j)
    for (int i = 0; i < board.cols; ++i)
      view.board_points.emplace_back(static_cast<float>(i * board.square_m),
                                     static_cast<float>(j * board.square_m), 0.0f);
  RefineInImage(grey, board.square_m, &view);
  return view;
}

#ifdef DSLAM_HAVE_ARUCO
double Marker(const BoardSpec& board) {
  return board.marker_m > 0 ? board.marker_m : 0.75 * board.square_m;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharuco(const BoardSpec& board) {
  return cv::aruco::CharucoBoard::create(
      board.cols + 1, board.rows + 1, static_cast<float>(board.square_m),
      static_cast<float>(Marker(board)),
      cv::aruco::getPredefinedDictionary(Dictionaries().at(board.dictionary)));
}

std::optional<BoardView> DetectCharuco(const cv::Mat& grey, const BoardSpec& board,
                                       const DetectOptions& options) {
  const auto charuco = MakeCharuco(board);
  std::vector<int> marker_ids;
  std::vector<std::vector<cv::Point2f>> marker_corners;
  cv::aruco::detectMarkers(grey, charuco->dictionary, marker_corners, marker_ids);
  if (marker_ids.empty()) return std::nullopt;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, charuco, corners, ids);
  if (static_cast<int>(ids.size()) < options.min_charuco_corners) return std::nullopt;
  // Corners on one line fix no homography (and no calibration).
  if (cv::aruco::testCharucoCornersCollinear(charuco, ids)) return std::nullopt;
  BoardView view;
  view.image = grey;
  view.image_size = grey.size();
  view.image_points = corners;
  for (int id : ids) view.board_points.push_back(charuco->chessboardCorners[id]);
  view.corner_clearance = 0.5 * (board.square_m - Marker(board)) / board.square_m;
  // OpenCV 4.6's interpolated ChArUco corners sit half a pixel off (+0.5, +0.5) on rendered
  // boards; refined again (with a window clear of the markers) they land within 0.07 px.
  RefineInImage(grey, board.square_m, &view);
  return view;
}
#endif

}  // namespace

bool CharucoAvailable() {
#ifdef DSLAM_HAVE_ARUCO
  return true;
#else
  return false;
#endif
}

void RefineCorners(const cv::Mat& grey, int half_window, std::vector<cv::Point2f>* corners) {
  cv::Mat smooth;
  cv::GaussianBlur(grey, smooth, cv::Size(0, 0), 1.0);
  cv::cornerSubPix(smooth, *corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
}

Status BoardSpec::Check() const {
  if (cols < 3 || rows < 3)
    return Status::Error("the board needs at least 3x3 inner corners (--cols, --rows)");
  if (!(square_m > 0) || !std::isfinite(square_m))
    return Status::Error("--square must be > 0 (metres)");
  if (type == BoardType::kCharuco) {
    if (!CharucoAvailable())
      return Status::Error(
          "--board charuco: this build's OpenCV has no aruco module (libopencv-contrib-dev)");
    if (!(marker_m >= 0) || marker_m >= square_m)
      return Status::Error("--marker must be smaller than --square");
    if (!Dictionaries().count(dictionary))
      return Status::Error("unknown --dictionary '" + dictionary + "' (e.g. DICT_4X4_50)");
    const int markers = ((cols + 1) * (rows + 1)) / 2;
    if (markers > DictionarySize(dictionary))
      return Status::Error("a " + std::to_string(cols + 1) + "x" + std::to_string(rows + 1) +
                           " ChArUco board needs " + std::to_string(markers) + " markers; " +
                           dictionary + " has " + std::to_string(DictionarySize(dictionary)));
  }
  return Status::Ok();
}

std::optional<BoardView> DetectBoard(const cv::Mat& grey, const BoardSpec& board,
                                     const DetectOptions& options) {
  CHECK_EQ(grey.type(), CV_8UC1) << "DetectBoard needs a grey 8-bit image";
  if (board.type == BoardType::kChessboard) return DetectChessboard(grey, board);
#ifdef DSLAM_HAVE_ARUCO
  return DetectCharuco(grey, board, options);
#else
  LOG(FATAL) << "ChArUco board without the aruco module (BoardSpec::Check refuses it)";
  return std::nullopt;
#endif
}

cv::Mat DrawBoard(const BoardSpec& board, int px_per_square, int margin_px) {
  const cv::Size squares((board.cols + 1) * px_per_square, (board.rows + 1) * px_per_square);
  cv::Mat out(squares.height + 2 * margin_px, squares.width + 2 * margin_px, CV_8UC1,
              cv::Scalar(255));
  cv::Mat inside = out(cv::Rect(margin_px, margin_px, squares.width, squares.height));
  if (board.type == BoardType::kChessboard) {
    for (int j = 0; j <= board.rows; ++j)
      for (int i = 0; i <= board.cols; ++i)
        if ((i + j) % 2 == 0)
          inside(cv::Rect(i * px_per_square, j * px_per_square, px_per_square, px_per_square))
              .setTo(0);
    return out;
  }
#ifdef DSLAM_HAVE_ARUCO
  cv::Mat drawn;
  MakeCharuco(board)->draw(squares, drawn, 0, 1);
  drawn.copyTo(inside);
#endif
  return out;
}

cv::Mat DrawDetection(const cv::Mat& grey, const BoardSpec& board, const BoardView* view) {
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  if (!view) {
    cv::putText(out, "board not found", cv::Point(10, 30), cv::FONT_HERSHEY_SIMPLEX, 0.8,
                cv::Scalar(0, 0, 255), 2);
    return out;
  }
  if (board.type == BoardType::kChessboard) {
    cv::drawChessboardCorners(out, cv::Size(board.cols, board.rows), view->image_points, true);
  } else {
    for (const cv::Point2f& p : view->image_points)
      cv::circle(out, p, 4, cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
  }
  cv::putText(out, std::to_string(view->image_points.size()) + " corners", cv::Point(10, 30),
              cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0, 200, 0), 2);
  return out;
}

}  // namespace dslam::tools
