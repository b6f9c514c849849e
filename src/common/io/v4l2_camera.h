// Live V4L2 camera: open by device path, negotiate size and format (GREY, YUYV or MJPEG,
// in that order of preference; a camera that offers another size than the asked one is an
// error), ask for a frame rate (VIDIOC_S_PARM), mmap streaming, driver timestamps, grey
// frames out. Frames the driver dropped (no free buffer) are counted from the sequence
// numbers' gaps.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/io/live_source.h"
#include "common/io/pixel_format.h"

namespace dslam::common {

struct V4l2Options {
  std::string device = "/dev/video0";
  int width = 640;
  int height = 480;
  double fps =
      30;  // asked with VIDIOC_S_PARM; the driver picks the nearest it has (0 = its default)
  int buffers = 4;
  int timeout_ms = 2000;  // a frame not arriving within this is an error (camera gone)
};

class V4l2Camera : public LiveSource {
 public:
  static Result<std::unique_ptr<V4l2Camera>> Open(const V4l2Options& options);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  Result<std::optional<Frame>> Next() override;
  cv::Size image_size() const override { return {width_, height_}; }
  int missed() const override { return missed_.load(); }
  // The rate the driver settled on (0 when it does not say).
  double fps() const override { return fps_; }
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
  double fps_ = 0;
  PixelFormat format_ = PixelFormat::kYuyv;
  std::vector<Buffer> buffers_;
  int index_ = 0;
  bool streaming_ = false;
  // Written by the thread calling Next(), read by any.
  std::atomic<int> missed_{0};
  std::optional<uint32_t> last_sequence_;  // the thread calling Next()
};

}  // namespace dslam::common
