// PLY point clouds (binary little-endian, x y z float + r g b uchar).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"

namespace dslam::common {

struct ColoredPoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  uint8_t r = 255, g = 255, b = 255;
};

Status WritePly(const std::vector<ColoredPoint>& points, const std::string& path);
Result<std::vector<ColoredPoint>> ReadPly(const std::string& path);

}  // namespace dslam::common
