// dslam-calibrate end to end on dslam-render --board-views: the written calibration against
// the rendered camera.yaml, the per-view table, the refusal of 3 views (exit 1, nothing
// written), the live path on a folder played as a camera (--camera-emulate, --show without a
// display) and bad flags.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/camera/calibration_io.h"
#include "model_difference.h"
#include "support/output_files.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;

class CalibrateToolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(DSLAM_BINARY_DIR) / "test_tmp" / ("calibrate_tool_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs a tool of the build (after `prefix`, e.g. "env -u DISPLAY"); returns its exit code,
  // its stdout and stderr in *out, *err.
  int Run(const std::string& tool, const std::string& args, std::string* out = nullptr,
          std::string* err = nullptr, const std::string& prefix = "") {
    const std::string out_file = (dir_ / "out.txt").string(),
                      err_file = (dir_ / "err.txt").string();
    const std::string cmd = prefix + " " + std::string(DSLAM_BINARY_DIR) + "/bin/" + tool + " " +
                            args + " > " + out_file + " 2> " + err_file;
    const int rc = std::system(cmd.c_str());
    if (out) *out = testing::ReadText(out_file);
    if (err) *err = testing::ReadText(err_file);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string Render(int views) {
    const std::string views_dir = (dir_ / "views").string();
    std::string err;
    EXPECT_EQ(Run("dslam-render", "--board-views " + std::to_string(views) + " --out " + views_dir,
                  nullptr, &err),
              0)
        << err;
    return views_dir;
  }

  fs::path dir_;
};

TEST_F(CalibrateToolTest, CalibratesRenderedViews) {
  const std::string views = Render(20);
  const std::string yaml = (dir_ / "camera.yaml").string(), detections = (dir_ / "det").string();
  std::string out, err;
  ASSERT_EQ(Run("dslam-calibrate",
                "--images " + views + " --out " + yaml + " --detections " + detections, &out, &err),
            0)
      << out << err;
  EXPECT_NE(out.find("20 images in " + views + ", the board found in 20"), std::string::npos)
      << out;
  EXPECT_NE(out.find("view_19.png"), std::string::npos) << out;
  EXPECT_NE(out.find("RMS reprojection error"), std::string::npos) << out;
  EXPECT_NE(out.find("wrote " + yaml), std::string::npos) << out;
  int drawn = 0;
  for (const auto& entry : fs::directory_iterator(detections))
    drawn += entry.path().extension() == ".png";
  EXPECT_EQ(drawn, 20);

  auto truth = common::LoadCalibration(views + "/camera.yaml");
  auto estimate = common::LoadCalibration(yaml);
  ASSERT_TRUE(truth.ok()) << truth.message();
  ASSERT_TRUE(estimate.ok()) << estimate.message();
  EXPECT_EQ(estimate->width, 640);
  EXPECT_EQ(estimate->height, 480);
  EXPECT_NEAR(estimate->fx, truth->fx, 0.005 * truth->fx);
  EXPECT_NEAR(estimate->fy, truth->fy, 0.005 * truth->fy);
  EXPECT_NEAR(estimate->cx, truth->cx, 0.005 * truth->cx);
  EXPECT_NEAR(estimate->cy, truth->cy, 0.005 * truth->cy);
  EXPECT_NEAR(estimate->distortion[0], truth->distortion[0], 0.01);
  const Eigen::Matrix3d turn = testing::BestRotation(*truth, *estimate);
  const double max_px = testing::MaxPixelDifference(*truth, *estimate, turn);
  std::printf(
      "dslam-calibrate on dslam-render --board-views 20: errors fx %.3f%% fy %.3f%% cx "
      "%.3f%% cy %.3f%%; the model over the image: max %.3f px after turning the camera "
      "frame by %.3f deg (%.3f px without)\n",
      100 * (estimate->fx / truth->fx - 1), 100 * (estimate->fy / truth->fy - 1),
      100 * (estimate->cx / truth->cx - 1), 100 * (estimate->cy / truth->cy - 1), max_px,
      Eigen::AngleAxisd(turn).angle() * 180 / 3.14159265358979323846,
      testing::MaxPixelDifference(*truth, *estimate, Eigen::Matrix3d::Identity()));
  EXPECT_LT(max_px, 0.3);
}

TEST_F(CalibrateToolTest, RefusesThreeViews) {
  const std::string views = Render(3);
  const std::string yaml = (dir_ / "camera.yaml").string();
  std::string err;
  EXPECT_EQ(Run("dslam-calibrate", "--images " + views + " --out " + yaml, nullptr, &err), 1);
  EXPECT_NE(err.find("only 3 views with the board found, need at least 8"), std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(yaml));
}

TEST_F(CalibrateToolTest, TakesStillViewsFromALiveSourceWithoutADisplay) {
  // Every view twice in a row: the board held still for two frames.
  const std::string views = Render(12);
  const fs::path frames = dir_ / "frames";
  fs::create_directories(frames);
  for (int i = 0; i < 12; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "view_%02d.png", i);
    for (const char* copy : {"a", "b"})
      fs::copy_file(fs::path(views) / name,
                    frames / (std::string(name).substr(0, 7) + copy + ".png"));
  }
  const std::string yaml = (dir_ / "camera.yaml").string(), saved = (dir_ / "saved").string();
  std::string out, err;
  ASSERT_EQ(Run("dslam-calibrate",
                "--camera-emulate " + frames.string() + " --views 12 --show --out " + yaml +
                    " --save-views " + saved,
                &out, &err, "env -u DISPLAY"),
            0)
      << out << err;
  EXPECT_NE(out.find("--show needs a display"), std::string::npos) << out;
  EXPECT_NE(out.find("view_11 taken"), std::string::npos) << out;
  EXPECT_NE(out.find("24 frames, 12 views taken"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(fs::path(saved) / "view_11.png"));
  EXPECT_TRUE(common::LoadCalibration(yaml).ok());
}

TEST_F(CalibrateToolTest, BadFlagsAreClearErrors) {
  std::string err;
  EXPECT_EQ(Run("dslam-calibrate", "--out x.yaml", nullptr, &err), 1);
  EXPECT_NE(err.find("give exactly one of --images DIR, --camera /dev/videoN"), std::string::npos)
      << err;
  EXPECT_EQ(Run("dslam-calibrate", "--images . --board hexagon", nullptr, &err), 1);
  EXPECT_NE(err.find("unknown --board 'hexagon'"), std::string::npos) << err;
  EXPECT_EQ(Run("dslam-calibrate", "--images . --cols 2", nullptr, &err), 1);
  EXPECT_NE(err.find("at least 3x3 inner corners"), std::string::npos) << err;
  EXPECT_EQ(Run("dslam-calibrate", "--images " + dir_.string(), nullptr, &err), 1);
  EXPECT_NE(err.find("no image files in"), std::string::npos) << err;
  EXPECT_EQ(Run("dslam-calibrate", "--camera /dev/video-none", nullptr, &err), 1);
  EXPECT_FALSE(err.empty());
  std::string out;
  EXPECT_EQ(Run("dslam-calibrate", "--help", &out), 0);
  EXPECT_NE(out.find("--min-views"), std::string::npos) << out;
}

}  // namespace
}  // namespace dslam::tools
