// dslam-render's files read back through the project's readers: ground truth
// (ReadTumTrajectory), camera.yaml (ReadOpenCvYaml), rgb.txt, the grey and depth PNGs.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/camera/calibration_io.h"
#include "common/io/trajectory_io.h"
#include "render/dataset_writer.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(DSLAM_BINARY_DIR) / "test_tmp" / name;
  fs::remove_all(dir);
  return dir.string();
}

DatasetOptions SmallDataset(const std::string& dir) {
  DatasetOptions options;
  options.sequence = "S01-B-N20";
  options.out_dir = dir;
  options.seconds = 0.5;
  options.fps = 10.0;
  options.width = 320;
  options.height = 240;
  options.depth = true;
  options.progress = false;
  return options;
}

std::vector<std::string> DataLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  return lines;
}

TEST(RenderDatasetTest, FilesReadBackThroughTheProjectReaders) {
  const DatasetOptions options = SmallDataset(TempDir("render_dataset"));
  const auto stats = WriteDataset(options);
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->frames, 5);

  const auto trajectory = common::ReadTumTrajectory(options.out_dir + "/groundtruth.txt");
  ASSERT_TRUE(trajectory.ok()) << trajectory.message();
  ASSERT_EQ(trajectory->size(), 5u);
  const SequenceSpec sequence = FindSequence(options.sequence).value();
  for (size_t i = 0; i < trajectory->size(); ++i) {
    const auto& pose = (*trajectory)[i];
    EXPECT_NEAR(pose.timestamp_s, sequence.time_offset_s + i / options.fps, 1e-6);
    const common::Rigid3d expected = WorldFromCam(sequence, i / options.fps);
    EXPECT_LT((pose.world_from_cam.translation - expected.translation).norm(), 1e-6);
    EXPECT_LT(pose.world_from_cam.rotation.angularDistance(expected.rotation), 1e-6);
  }

  const auto camera = common::ReadOpenCvYaml(options.out_dir + "/camera.yaml");
  ASSERT_TRUE(camera.ok()) << camera.message();
  const common::PinholeCamera expected_camera = DefaultCamera(320, 240);
  EXPECT_EQ(camera->width, 320);
  EXPECT_EQ(camera->height, 240);
  EXPECT_DOUBLE_EQ(camera->fx, expected_camera.fx);
  EXPECT_DOUBLE_EQ(camera->cy, expected_camera.cy);
  EXPECT_FALSE(camera->HasDistortion());

  const auto rgb = DataLines(options.out_dir + "/rgb.txt");
  ASSERT_EQ(rgb.size(), 5u);
  for (const std::string& line : rgb) {
    std::istringstream fields(line);
    double stamp;
    std::string file;
    ASSERT_TRUE(fields >> stamp >> file) << line;
    const cv::Mat image = cv::imread(options.out_dir + "/" + file, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << file;
    EXPECT_EQ(image.type(), CV_8UC1);
    EXPECT_EQ(image.cols, 320);
  }
  EXPECT_EQ(DataLines(options.out_dir + "/depth.txt").size(), 5u);
  EXPECT_TRUE(fs::file_size(options.out_dir + "/relative_poses.json") > 0);
  EXPECT_TRUE(fs::file_size(options.out_dir + "/README.md") > 0);
}

TEST(RenderDatasetTest, ImagesAndDepthMatchAnInProcessRender) {
  const DatasetOptions options = SmallDataset(TempDir("render_dataset_depth"));
  ASSERT_TRUE(WriteDataset(options).ok());
  const Scene scene = BuildScene(SceneOptions()).value();
  Rasteriser rasteriser(&scene, DefaultCamera(320, 240));
  const double t = 2 / options.fps;
  const RenderedFrame frame = rasteriser.Render(WorldFromCam(FindSequence(options.sequence).value(), t));

  const cv::Mat depth_png = cv::imread(options.out_dir + "/depth/000002.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_png.type(), CV_16UC1);
  cv::Mat depth_m;
  depth_png.convertTo(depth_m, CV_32F, 1.0 / kDepthPngScale);
  EXPECT_LT(cv::norm(depth_m, frame.depth_m, cv::NORM_INF), 0.6 / kDepthPngScale);

  const cv::Mat grey = cv::imread(options.out_dir + "/rgb/000002.png", cv::IMREAD_UNCHANGED);
  cv::Mat expected;
  frame.intensity.convertTo(expected, CV_8U, 255.0);
  const double mean_abs = cv::norm(grey, expected, cv::NORM_L1) / grey.total();
  EXPECT_GT(mean_abs, 0.3);  // the default sensor noise is there
  EXPECT_LT(mean_abs, 1.5);  // and mild
}

TEST(RenderDatasetTest, RelativePosesListEverySequence) {
  const DatasetOptions options = SmallDataset(TempDir("render_dataset_json"));
  fs::create_directories(options.out_dir);
  const std::string path = options.out_dir + "/relative_poses.json";
  ASSERT_TRUE(WriteRelativePoses(options, path).ok());
  std::ifstream in(path);
  std::stringstream json;
  json << in.rdbuf();
  for (const SequenceSpec& s : Sequences()) {
    EXPECT_NE(json.str().find("\"sequence\": \"" + s.name + "\""), std::string::npos) << s.name;
  }
  EXPECT_NE(json.str().find("this_first_from_other_first"), std::string::npos);
  EXPECT_NE(json.str().find("overlap_full_path"), std::string::npos);
}

TEST(RenderDatasetTest, RejectsBadOptions) {
  DatasetOptions options = SmallDataset(TempDir("render_dataset_bad"));
  options.sequence = "S01-D-0";
  EXPECT_FALSE(WriteDataset(options).ok());
  options = SmallDataset("");
  EXPECT_FALSE(WriteDataset(options).ok());
  options = SmallDataset(TempDir("render_dataset_bad"));
  options.fps = 0.0;
  EXPECT_FALSE(WriteDataset(options).ok());
}

}  // namespace
}  // namespace dslam::tools
