#include "common/io/pixel_format.h"

#include <cstring>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::common {

Result<cv::Mat> ConvertToGrey(PixelFormat format, const uint8_t* data, size_t size, int width,
                              int height, int bytes_per_line) {
  if (width <= 0 || height <= 0) return Status::Error("pixel format: bad image size");
  switch (format) {
    case PixelFormat::kGrey: {
      const size_t stride = bytes_per_line > 0 ? bytes_per_line : width;
      if (size < stride * (height - 1) + width) return Status::Error("GREY buffer too small");
      cv::Mat grey(height, width, CV_8UC1);
      for (int y = 0; y < height; ++y) std::memcpy(grey.ptr(y), data + y * stride, width);
      return grey;
    }
    case PixelFormat::kYuyv: {
      // Y0 U Y1 V: luma is every even byte.
      const size_t stride = bytes_per_line > 0 ? bytes_per_line : 2 * width;
      if (width % 2 != 0) return Status::Error("YUYV needs an even width");
      if (size < stride * (height - 1) + 2 * width) return Status::Error("YUYV buffer too small");
      cv::Mat grey(height, width, CV_8UC1);
      for (int y = 0; y < height; ++y) {
        const uint8_t* row = data + y * stride;
        uint8_t* out = grey.ptr(y);
        for (int x = 0; x < width; ++x) out[x] = row[2 * x];
      }
      return grey;
    }
    case PixelFormat::kMjpeg: {
      if (size == 0) return Status::Error("MJPEG frame is empty");
      const cv::Mat buffer(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data));
      cv::Mat grey = cv::imdecode(buffer, cv::IMREAD_GRAYSCALE);
      if (grey.empty()) return Status::Error("MJPEG frame does not decode");
      if (grey.cols != width || grey.rows != height)
        return Status::Error("MJPEG frame size differs from the negotiated size");
      return grey;
    }
  }
  return Status::Error("unknown pixel format");
}

}  // namespace dslam::common
