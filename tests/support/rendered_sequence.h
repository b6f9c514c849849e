// A rendered sequence shared by the tests that replay it. ctest runs every test case in a
// process of its own and several at once, so the first process to need a sequence renders
// it into a private folder and renames that into place: a reader never sees a half-written
// sequence, and a process that loses the race drops its own copy and uses the winner's.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

#include "render/dataset_writer.h"

namespace dslam::testing {

// The folder of `sequence` rendered at `fps` for `seconds` (TUM layout, camera.yaml beside),
// with the sensor's radial vignetting when `vignetting` is set, width x height pixels.
inline std::string RenderedSequence(const std::string& sequence, double seconds, double fps,
                                    bool vignetting = false, int width = 640, int height = 480) {
  namespace fs = std::filesystem;
  std::ostringstream name;
  name << sequence << "-" << seconds << "s-" << fps << "fps" << (vignetting ? "-vignetting" : "");
  if (width != 640 || height != 480) name << "-" << width << "x" << height;
  const fs::path root = fs::path(DSLAM_BINARY_DIR) / "test_out" / "rendered";
  const fs::path dir = root / name.str();
  if (fs::exists(dir / "groundtruth.txt")) return dir.string();

  const fs::path tmp = root / (name.str() + ".tmp." + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(root);
  tools::DatasetOptions o;
  o.sequence = sequence;
  o.out_dir = tmp.string();
  o.seconds = seconds;
  o.fps = fps;
  o.progress = false;
  o.sensor.vignetting = vignetting;
  o.width = width;
  o.height = height;
  const auto r = tools::WriteDataset(o);
  EXPECT_TRUE(r.ok()) << r.message();
  fs::rename(tmp, dir, ec);  // fails when another process got there first: use its copy
  if (ec) fs::remove_all(tmp, ec);
  return dir.string();
}

}  // namespace dslam::testing
