// Live V4L2 camera: open by device path, negotiate size and format (GREY, YUYV or MJPEG,
// in that order of preference), mmap streaming, driver timestamps, grey frames out.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/io/pixel_format.h"
#include "common/io/sequence_reader.h"

namespace dslam::common {

struct V4l2Options {
  std::string device = "/dev/video0";
  int width = 640;
  int height = 480;
  int buffers = 4;
  int timeout_ms = 2000;  // a frame not arriving within this is an error (camera gone)
};

class V4l2Camera : public SequenceReader {
 public:
  static Result<std::unique_ptr<V4l2Camera>> Open(const V4l2Options& options);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  Result<std::optional<Frame>> Next() override;
  int size() const override { return -1; }
  cv::Size image_size() const override { return {width_, height_}; }
  PixelFormat format() const { return format_; }

 private:
  V4l2Camera() = default;
  Status Start();

  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };
  int fd_ = -1;
  int width_ = 0, height_ = 0, bytes_per_line_ = 0;
  int timeout_ms_ = 2000;
  PixelFormat format_ = PixelFormat::kYuyv;
  std::vector<Buffer> buffers_;
  int index_ = 0;
  bool streaming_ = false;
};

}  // namespace dslam::common
