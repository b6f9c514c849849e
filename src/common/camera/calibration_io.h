// Camera calibration files: OpenCV YAML (read and write; the layout cv::calibrateCamera
// tooling writes: image_width, image_height, camera_matrix, distortion_coefficients),
// KITTI calib.txt (P0) and EuRoC sensor.yaml (intrinsics, distortion_coefficients,
// resolution). LoadCalibration picks the reader from the file's content.
#pragma once

#include <string>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"

namespace dslam::common {

Result<PinholeCamera> ReadOpenCvYaml(const std::string& path);
Status WriteOpenCvYaml(const PinholeCamera& camera, const std::string& path);
// KITTI calib.txt has no image size: width/height come from the caller (e.g. first image).
Result<PinholeCamera> ReadKittiCalib(const std::string& path, int width, int height);
Result<PinholeCamera> ReadEurocSensorYaml(const std::string& path);

// Detects the format. For KITTI, width/height must be given (0 = unknown: error).
Result<PinholeCamera> LoadCalibration(const std::string& path, int width = 0, int height = 0);

}  // namespace dslam::common
