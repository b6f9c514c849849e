// Conversion of V4L2 pixel formats to grey images. Kept apart from the device code so it
// can be tested without a camera.
#pragma once

#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::common {

enum class PixelFormat { kGrey, kYuyv, kMjpeg };

// `bytes_per_line` 0 = tightly packed. MJPEG ignores width/height except for a size check.
Result<cv::Mat> ConvertToGrey(PixelFormat format, const uint8_t* data, size_t size, int width,
                              int height, int bytes_per_line = 0);

}  // namespace dslam::common
