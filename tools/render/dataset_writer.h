// Writes one rendered sequence in the TUM RGB-D layout (see docs/dataset.md):
//   rgb.txt, rgb/NNNNNN.png (8-bit grey), groundtruth.txt (TUM, camera-to-world, metres),
//   camera.yaml (OpenCV YAML), optional depth.txt + depth/NNNNNN.png (16-bit, 5000 per
//   metre, 0 = no surface), relative_poses.json, README.md.
#pragma once

#include <cstdint>
#include <string>

#include "common/core/status.h"
#include "common/geometry/rigid3.h"
#include "render/paths.h"
#include "render/sensor.h"

namespace dslam::tools {

constexpr double kDepthPngScale = 5000.0;  // depth PNG value per metre (TUM convention)

struct DatasetOptions {
  std::string sequence = "S01-A-0";
  std::string out_dir;
  double seconds = 10.0;
  double fps = 30.0;
  uint32_t seed = 1;
  SensorOptions sensor;
  bool blur = false;  // motion blur: average of sub-frames over 80% of the frame period
  bool depth = false;
  int width = 640;
  int height = 480;
  std::string texture_dir;
  bool progress = true;  // progress line on stderr

  common::Status Check() const;
  int NumFrames() const;
};

struct DatasetStats {
  int frames = 0;
  double render_seconds = 0.0;  // CPU time of rasterising + sensor model (no PNG encoding)
  double total_seconds = 0.0;
};

common::Result<DatasetStats> WriteDataset(const DatasetOptions& options);

// The files beside the images (exposed for tests).
common::Status WriteRelativePoses(const DatasetOptions& options, const std::string& path);
common::Status WriteReadme(const DatasetOptions& options, const std::string& path);

}  // namespace dslam::tools
