// dslam-calibrate's library on chessboard views rendered with a known camera (render/board.h):
// corner accuracy, the image-only view measures, the live view selection, the refusals
// (too few, too similar, bad fit) and the bars on 20 views: fx fy cx cy within 0.5 % and
// the fitted model within 0.3 px of the true one over the image; the YAML round trip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <utility>

#include <Eigen/Geometry>

#include "calibrate/calibration.h"
#include "common/camera/calibration_io.h"
#include "model_difference.h"
#include "render/board.h"
#include "render/sensor.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

class CalibrateTest : public ::testing::Test {
 protected:
  CalibrateTest() : camera_(BoardCamera(640, 480)), renderer_(camera_, target_, 4) {}

  cv::Mat Render(const common::Rigid3d& cam_from_board, uint32_t noise_seed) const {
    SensorOptions sensor;
    sensor.noise_sigma = 1.5;
    return ApplySensor(renderer_.Render(cam_from_board), 0.0, noise_seed, sensor);
  }
  std::vector<BoardView> Detect(const std::vector<common::Rigid3d>& poses) const {
    std::vector<BoardView> views;
    for (size_t i = 0; i < poses.size(); ++i) {
      auto view = DetectBoard(Render(poses[i], 100 + static_cast<uint32_t>(i)), board_);
      EXPECT_TRUE(view.has_value()) << "view " << i;
      if (!view) continue;
      view->name = "view_" + std::to_string(i);
      views.push_back(*view);
    }
    return views;
  }
  double MaxPixelDifference(const common::PinholeCamera& estimate,
                            const Eigen::Matrix3d& estimate_from_true) const {
    return testing::MaxPixelDifference(camera_, estimate, estimate_from_true);
  }
  Eigen::Matrix3d BestRotation(const common::PinholeCamera& estimate) const {
    return testing::BestRotation(camera_, estimate);
  }

  ChessboardTarget target_;  // 9x6 inner corners, 25 mm squares, as BoardSpec's defaults
  BoardSpec board_;
  common::PinholeCamera camera_;
  BoardRenderer renderer_;
};

TEST_F(CalibrateTest, RendererInvertsTheDistortion) {
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(639, 479),
                                    Eigen::Vector2d(320, 10), Eigen::Vector2d(5, 400)}) {
    const Eigen::Vector2d n = PixelToNormalised(camera_, px);
    EXPECT_LT((camera_.ProjectDistorted({n.x(), n.y(), 1.0}) - px).norm(), 1e-9);
  }
}

TEST_F(CalibrateTest, DetectedCornersAreWhereTheTrueCameraProjectsThem) {
  const auto poses = BoardPoses(camera_, target_, 6, 1);
  double sum = 0, worst = 0;
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  int n = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    auto view = DetectBoard(Render(poses[i], 7 + static_cast<uint32_t>(i)), board_);
    ASSERT_TRUE(view.has_value()) << "view " << i;
    ASSERT_EQ(view->image_points.size(), 54u);
    // The corner order may start at either end of the board.
    const Eigen::Vector3d first(view->board_points[0].x, view->board_points[0].y, 0);
    const Eigen::Vector2d p0 = camera_.ProjectDistorted(poses[i] * first);
    const bool reversed =
        (p0 - Eigen::Vector2d(view->image_points[0].x, view->image_points[0].y)).norm() > 5;
    for (size_t k = 0; k < 54; ++k) {
      const cv::Point3f& b = view->board_points[reversed ? 53 - k : k];
      const Eigen::Vector2d truth =
          camera_.ProjectDistorted(poses[i] * Eigen::Vector3d(b.x, b.y, 0));
      const Eigen::Vector2d d =
          Eigen::Vector2d(view->image_points[k].x, view->image_points[k].y) - truth;
      sum += d.norm();
      worst = std::max(worst, d.norm());
      bias += d;
      ++n;
    }
  }
  bias /= n;
  std::printf("corner error: mean %.3f px, max %.3f px, bias (%.3f, %.3f) px\n", sum / n, worst,
              bias.x(), bias.y());
  EXPECT_LT(sum / n, 0.1);
  EXPECT_LT(worst, 0.4);
  EXPECT_LT(bias.norm(), 0.03);  // no half-pixel convention slip
}

TEST_F(CalibrateTest, TiltIsZeroFacingTheCameraAndTheDepthRangeWhenTilted) {
  const Eigen::Vector3d centre(target_.Centre().x(), target_.Centre().y(), 0);
  const Eigen::Quaterniond facing = Eigen::Quaterniond::Identity();
  const auto front =
      DetectBoard(Render(common::Rigid3d(facing, Eigen::Vector3d(0, 0, 0.5) - centre), 1), board_);
  ASSERT_TRUE(front.has_value());
  EXPECT_LT(cv::norm(MeasureView(*front).tilt), 0.01);

  // Turned 35 degrees about the vertical axis: the left side recedes.
  const Eigen::Quaterniond turned(Eigen::AngleAxisd(35 * kPi / 180, Eigen::Vector3d::UnitY()));
  const common::Rigid3d pose(turned, Eigen::Vector3d(0, 0, 0.5) - (turned * centre));
  const auto view = DetectBoard(Render(pose, 2), board_);
  ASSERT_TRUE(view.has_value());
  double z_min = 1e9, z_max = 0, z_mean = 0;
  for (const cv::Point3f& b : view->board_points) {
    const double z = (pose * Eigen::Vector3d(b.x, b.y, 0)).z();
    z_min = std::min(z_min, z);
    z_max = std::max(z_max, z);
    z_mean += z / view->board_points.size();
  }
  const cv::Point2d tilt = MeasureView(*view).tilt;
  EXPECT_NEAR(cv::norm(tilt), (z_max - z_min) / z_mean, 0.01);
  EXPECT_LT(tilt.x, -0.95 * cv::norm(tilt));  // receding to the left (-u)
}

TEST_F(CalibrateTest, TwentyViewsGiveTheTrueCamera) {
  const auto views = Detect(BoardPoses(camera_, target_, 20, 1));
  ASSERT_EQ(views.size(), 20u);
  CalibrationOptions options;
  auto result = Calibrate(views, options);
  ASSERT_TRUE(result.ok()) << result.message();
  EXPECT_TRUE(CheckQuality(*result, options).ok());
  const common::PinholeCamera& c = result->camera;
  const Eigen::Matrix3d turn = BestRotation(c);
  const double max_px = MaxPixelDifference(c, turn);
  const double raw_px = MaxPixelDifference(c, Eigen::Matrix3d::Identity());
  std::printf("%s", FormatReport(*result).c_str());
  std::printf(
      "errors: fx %.3f%% fy %.3f%% cx %.3f%% cy %.3f%%; the model over the image: max "
      "%.3f px after turning the camera frame by %.3f deg (%.3f px without)\n",
      100 * (c.fx / camera_.fx - 1), 100 * (c.fy / camera_.fy - 1), 100 * (c.cx / camera_.cx - 1),
      100 * (c.cy / camera_.cy - 1), max_px, Eigen::AngleAxisd(turn).angle() * 180 / kPi, raw_px);
  EXPECT_NEAR(c.fx, camera_.fx, 0.005 * camera_.fx);
  EXPECT_NEAR(c.fy, camera_.fy, 0.005 * camera_.fy);
  EXPECT_NEAR(c.cx, camera_.cx, 0.005 * camera_.cx);
  EXPECT_NEAR(c.cy, camera_.cy, 0.005 * camera_.cy);
  EXPECT_LT(max_px, 0.3);
  EXPECT_LT(raw_px, 1.0);
  EXPECT_LT(Eigen::AngleAxisd(turn).angle(), 0.2 * kPi / 180);
  EXPECT_LT(result->rms_px, 0.1);
  ASSERT_EQ(result->views.size(), 20u);
  for (const ViewError& v : result->views) {
    EXPECT_EQ(v.corners, 54);
    EXPECT_GE(v.tilt_deg, 18.0) << v.name;  // the renderer tilts 20-45 degrees
    EXPECT_LE(v.tilt_deg, 47.0) << v.name;
  }
}

TEST_F(CalibrateTest, TheWrittenYamlLoadsBackToTheSameCamera) {
  auto result = Calibrate(Detect(BoardPoses(camera_, target_, 12, 3)), CalibrationOptions());
  ASSERT_TRUE(result.ok()) << result.message();
  const fs::path dir = fs::path(DSLAM_BINARY_DIR) / "test_tmp" / "calibrate_yaml";
  fs::create_directories(dir);
  const std::string path = (dir / "camera.yaml").string();
  ASSERT_TRUE(common::WriteOpenCvYaml(result->camera, path).ok());
  auto loaded = common::LoadCalibration(path);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  const common::PinholeCamera& a = result->camera;
  EXPECT_EQ(loaded->width, a.width);
  EXPECT_EQ(loaded->height, a.height);
  EXPECT_EQ(loaded->fx, a.fx);
  EXPECT_EQ(loaded->fy, a.fy);
  EXPECT_EQ(loaded->cx, a.cx);
  EXPECT_EQ(loaded->cy, a.cy);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(loaded->distortion[i], a.distortion[i]) << i;
}

TEST_F(CalibrateTest, RefusesTooFewViews) {
  const auto views = Detect(BoardPoses(camera_, target_, 3, 1));
  auto result = Calibrate(views, CalibrationOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.message().find("only 3 views with the board found, need at least 8"),
            std::string::npos)
      << result.message();
}

TEST_F(CalibrateTest, RefusesNearIdenticalViews) {
  const common::Rigid3d pose = BoardPoses(camera_, target_, 1, 1).front();
  std::vector<common::Rigid3d> poses;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Quaterniond wobble(
        Eigen::AngleAxisd(0.003 * i, Eigen::Vector3d(1, 1, 0).normalized()));
    poses.emplace_back(wobble * pose.rotation,
                       pose.translation + Eigen::Vector3d(0.0005 * i, 0, 0));
  }
  const auto views = Detect(poses);
  ASSERT_EQ(views.size(), 10u);
  auto result = Calibrate(views, CalibrationOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.message().find("too similar"), std::string::npos) << result.message();
  EXPECT_NE(result.message().find("tilt strength"), std::string::npos) << result.message();
  EXPECT_NE(result.message().find("cover"), std::string::npos) << result.message();
}

TEST_F(CalibrateTest, RefusesBoardsFacingTheCameraAllOverTheImage) {
  // Spread over the image (coverage passes) but never tilted: the focal length is free.
  std::vector<common::Rigid3d> poses;
  const Eigen::Vector3d centre(target_.Centre().x(), target_.Centre().y(), 0);
  for (int i = 0; i < 12; ++i) {
    const double x = -0.12 + 0.08 * (i % 4), y = -0.09 + 0.09 * (i / 4);
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.03 * (i - 6), Eigen::Vector3d::UnitZ()));
    poses.emplace_back(turn, Eigen::Vector3d(x, y, 0.5 + 0.01 * i) - (turn * centre));
  }
  const auto views = Detect(poses);
  ASSERT_EQ(views.size(), 12u);
  // Barrel distortion alone bends the off-centre boards as if they were tilted outwards;
  // without it (Calibrate takes it out with its first fit) they face the camera.
  const ViewDiversity distorted = MeasureDiversity(views);
  const ViewDiversity d = MeasureDiversity(views, &camera_);
  std::printf("tilt strength %.3f, %.3f with the distortion taken out\n", distorted.tilt_strength,
              d.tilt_strength);
  EXPECT_GE(d.coverage, 0.5);
  EXPECT_LT(d.tilt_strength, 0.02);
  auto result = Calibrate(views, CalibrationOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.message().find("tilt strength"), std::string::npos) << result.message();
  EXPECT_EQ(result.message().find("cover"), std::string::npos) << result.message();
}

TEST_F(CalibrateTest, RefusesABadFit) {
  auto views = Detect(BoardPoses(camera_, target_, 10, 2));
  // Corners off by up to 3 px (a blurred, moving or bent board): a poor fit.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> off(-3.0f, 3.0f);
  for (BoardView& v : views) {
    v.image = cv::Mat();  // no refinement from the images
    for (cv::Point2f& p : v.image_points) p += cv::Point2f(off(rng), off(rng));
  }
  CalibrationOptions options;
  auto result = Calibrate(views, options);
  ASSERT_TRUE(result.ok()) << result.message();
  const common::Status quality = CheckQuality(*result, options);
  ASSERT_FALSE(quality.ok()) << "RMS " << result->rms_px;
  EXPECT_NE(quality.message().find("RMS reprojection error"), std::string::npos)
      << quality.message();
}

TEST_F(CalibrateTest, SelectorTakesStillViewsThatDiffer) {
  const auto poses = BoardPoses(camera_, target_, 2, 1);
  const auto a = DetectBoard(Render(poses[0], 1), board_);
  const auto a_again = DetectBoard(Render(poses[0], 2), board_);  // same pose, other noise
  const auto b = DetectBoard(Render(poses[1], 3), board_);
  const auto b_again = DetectBoard(Render(poses[1], 4), board_);
  ASSERT_TRUE(a && a_again && b && b_again);
  ViewSelector selector;
  EXPECT_FALSE(selector.Offer(a));       // first sighting: not yet known to be still
  EXPECT_TRUE(selector.Offer(a_again));  // still: taken
  EXPECT_FALSE(selector.Offer(a));       // still, but the same view
  EXPECT_FALSE(selector.Offer(b));       // moved
  EXPECT_TRUE(selector.Offer(b_again));  // still and new
  EXPECT_FALSE(selector.Offer(std::nullopt));
  EXPECT_FALSE(selector.Offer(a));        // board lost in between: arms again
  EXPECT_FALSE(selector.Offer(a_again));  // still, but taken before
  EXPECT_EQ(selector.taken().size(), 2u);
}

// A ChArUco board (7x5 inner corners, 30 mm squares, 22 mm markers) drawn by OpenCV, as the
// picture on the rendered board: the first inner corner at the board frame's origin.
class CharucoTest : public CalibrateTest {
 protected:
  void SetUp() override {
    if (!CharucoAvailable()) GTEST_SKIP() << "this build's OpenCV has no aruco module";
    charuco_.type = BoardType::kCharuco;
    charuco_.cols = 7;
    charuco_.rows = 5;
    charuco_.square_m = 0.03;
    charuco_.marker_m = 0.022;
    auto picture = std::make_shared<Texture>();
    DrawBoard(charuco_, 100, 0).convertTo(picture->texels, CV_32F, 1.0 / 255);
    charuco_target_.cols = 7;
    charuco_target_.rows = 5;
    charuco_target_.square_m = 0.03;
    charuco_target_.margin_m = 0.015;
    charuco_target_.pattern = picture;
    charuco_renderer_ = std::make_unique<BoardRenderer>(camera_, charuco_target_, 4);
  }
  std::optional<BoardView> DetectCharuco(const common::Rigid3d& pose, uint32_t noise_seed) const {
    SensorOptions sensor;
    sensor.noise_sigma = 1.5;
    return DetectBoard(ApplySensor(charuco_renderer_->Render(pose), 0.0, noise_seed, sensor),
                       charuco_);
  }
  // OpenCV's board frame has its origin one square before the first inner corner.
  Eigen::Vector3d InTarget(const cv::Point3f& p) const {
    return {p.x - charuco_.square_m, p.y - charuco_.square_m, 0.0};
  }

  BoardSpec charuco_;
  ChessboardTarget charuco_target_;
  std::unique_ptr<BoardRenderer> charuco_renderer_;
};

TEST_F(CharucoTest, CornersAreWhereTheTrueCameraProjectsThem) {
  const auto poses = BoardPoses(camera_, charuco_target_, 6, 1);
  double sum = 0;
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  int n = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto view = DetectCharuco(poses[i], 30 + static_cast<uint32_t>(i));
    ASSERT_TRUE(view.has_value()) << "view " << i;
    EXPECT_GE(view->image_points.size(), 30u);
    EXPECT_LT(view->corner_clearance, 0.2);
    for (size_t k = 0; k < view->image_points.size(); ++k) {
      const Eigen::Vector2d d =
          Eigen::Vector2d(view->image_points[k].x, view->image_points[k].y) -
          camera_.ProjectDistorted(poses[i] * InTarget(view->board_points[k]));
      sum += d.norm();
      bias += d;
      ++n;
    }
  }
  bias /= n;
  std::printf("ChArUco corner error: mean %.3f px, bias (%.3f, %.3f) px\n", sum / n, bias.x(),
              bias.y());
  EXPECT_LT(sum / n, 0.1);
  EXPECT_LT(bias.norm(), 0.03);
}

TEST_F(CharucoTest, TwentyViewsGiveTheTrueCamera) {
  std::vector<BoardView> views;
  const auto poses = BoardPoses(camera_, charuco_target_, 20, 1);
  for (size_t i = 0; i < poses.size(); ++i) {
    auto view = DetectCharuco(poses[i], 60 + static_cast<uint32_t>(i));
    ASSERT_TRUE(view.has_value()) << "view " << i;
    view->name = "view_" + std::to_string(i);
    views.push_back(*view);
  }
  CalibrationOptions options;
  auto result = Calibrate(views, options);
  ASSERT_TRUE(result.ok()) << result.message();
  EXPECT_TRUE(CheckQuality(*result, options).ok());
  const common::PinholeCamera& c = result->camera;
  const double max_px = MaxPixelDifference(c, BestRotation(c));
  std::printf(
      "ChArUco: RMS %.3f px; errors fx %.3f%% fy %.3f%% cx %.3f%% cy %.3f%%; the model "
      "over the image: max %.3f px after the best turn\n",
      result->rms_px, 100 * (c.fx / camera_.fx - 1), 100 * (c.fy / camera_.fy - 1),
      100 * (c.cx / camera_.cx - 1), 100 * (c.cy / camera_.cy - 1), max_px);
  EXPECT_NEAR(c.fx, camera_.fx, 0.005 * camera_.fx);
  EXPECT_NEAR(c.fy, camera_.fy, 0.005 * camera_.fy);
  EXPECT_NEAR(c.cx, camera_.cx, 0.005 * camera_.cx);
  EXPECT_NEAR(c.cy, camera_.cy, 0.005 * camera_.cy);
  EXPECT_LT(max_px, 0.3);
}

TEST(BoardSpecTest, ChecksItsFlags) {
  BoardSpec board;
  EXPECT_TRUE(board.Check().ok());
  board.cols = 2;
  EXPECT_FALSE(board.Check().ok());
  board.cols = 9;
  board.square_m = 0;
  EXPECT_FALSE(board.Check().ok());
  board.square_m = 0.03;
  board.type = BoardType::kCharuco;
  EXPECT_EQ(board.Check().ok(), CharucoAvailable());
  if (CharucoAvailable()) {
    board.dictionary = "DICT_9X9_1";
    EXPECT_FALSE(board.Check().ok());
    board.dictionary = "DICT_4X4_50";
    board.cols = 11;  // 12x7 squares: 42 markers, fits 50
    EXPECT_TRUE(board.Check().ok());
    board.rows = 8;  // 12x9 squares: 54 markers
    EXPECT_FALSE(board.Check().ok());
  }
}

}  // namespace
}  // namespace dslam::tools
