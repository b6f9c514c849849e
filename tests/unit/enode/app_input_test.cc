// Where the enode finds a dataset's calibration when --calib is not given, and the
// --camera-size parser.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "enode/app_input.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("dslam_app_input_" + std::to_string(getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void Touch(const fs::path& file) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << "x\n";
}

TEST(DatasetCalibration, EachFormatFindsItsOwnFile) {
  const fs::path kitti = FreshDir("kitti");
  Touch(kitti / "calib.txt");
  EXPECT_EQ(DatasetCalibration(kitti.string(), "kitti"), (kitti / "calib.txt").string());
  const fs::path euroc = FreshDir("euroc");
  Touch(euroc / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_EQ(DatasetCalibration(euroc.string(), "euroc"),
            (euroc / "mav0" / "cam0" / "sensor.yaml").string());
  const fs::path tum = FreshDir("tum");
  Touch(tum / "camera.yaml");
  EXPECT_EQ(DatasetCalibration(tum.string(), "tum"), (tum / "camera.yaml").string());
  EXPECT_EQ(DatasetCalibration(tum.string(), "folder"), (tum / "camera.yaml").string());
}

TEST(DatasetCalibration, NoneWhereTheFileIsMissingOrOfAnotherFormat) {
  const fs::path kitti = FreshDir("kitti_only");
  Touch(kitti / "calib.txt");
  EXPECT_EQ(DatasetCalibration(kitti.string(), "tum"), "");    // camera.yaml expected
  EXPECT_EQ(DatasetCalibration(kitti.string(), "euroc"), "");
  const fs::path dir_named_like_it = FreshDir("dir");
  fs::create_directories(dir_named_like_it / "calib.txt");  // a folder, not a file
  EXPECT_EQ(DatasetCalibration(dir_named_like_it.string(), "kitti"), "");
  EXPECT_EQ(DatasetCalibration("", "kitti"), "");
  EXPECT_EQ(DatasetCalibration((kitti / "no_such").string(), "kitti"), "");
}

TEST(ParseImageSize, ReadsWidthByHeightAndRefusesTheRest) {
  int w = 0, h = 0;
  ASSERT_TRUE(ParseImageSize("640x480", &w, &h).ok());
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 480);
  for (const char* bad : {"640", "640x", "x480", "0x480", "640x-1", "640x480x3", "axb"})
    EXPECT_FALSE(ParseImageSize(bad, &w, &h).ok()) << bad;
}

}  // namespace
}  // namespace dslam::enode
