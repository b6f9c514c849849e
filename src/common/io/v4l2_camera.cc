#include "common/io/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace dslam::common {
namespace {

int Ioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

}  // namespace

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::Open(const V4l2Options& options) {
  std::unique_ptr<V4l2Camera> cam(new V4l2Camera());
  cam->timeout_ms_ = options.timeout_ms;
  cam->fd_ = ::open(options.device.c_str(), O_RDWR | O_NONBLOCK);
  if (cam->fd_ < 0) {
    if (errno == EBUSY) return Status::Error("camera " + options.device + " is busy");
    return Status::Error(Errno("cannot open camera " + options.device));
  }
  v4l2_capability cap{};
  if (Ioctl(cam->fd_, VIDIOC_QUERYCAP, &cap) < 0)
    return Status::Error(Errno(options.device + " is not a V4L2 device"));
  if (!(cap.capabilities & V4L2_CAP_VIDEO_CAPTURE) || !(cap.capabilities & V4L2_CAP_STREAMING))
    return Status::Error(options.device + " cannot capture video by streaming");

  const std::pair<uint32_t, PixelFormat> preferred[] = {{V4L2_PIX_FMT_GREY, PixelFormat::kGrey},
                                                        {V4L2_PIX_FMT_YUYV, PixelFormat::kYuyv},
                                                        {V4L2_PIX_FMT_MJPEG, PixelFormat::kMjpeg}};
  bool negotiated = false;
  for (const auto& [fourcc, format] : preferred) {
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = options.width;
    fmt.fmt.pix.height = options.height;
    fmt.fmt.pix.pixelformat = fourcc;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (Ioctl(cam->fd_, VIDIOC_S_FMT, &fmt) < 0 || fmt.fmt.pix.pixelformat != fourcc) continue;
    cam->width_ = static_cast<int>(fmt.fmt.pix.width);
    cam->height_ = static_cast<int>(fmt.fmt.pix.height);
    cam->bytes_per_line_ = static_cast<int>(fmt.fmt.pix.bytesperline);
    cam->format_ = format;
    negotiated = true;
    break;
  }
  if (!negotiated)
    return Status::Error(options.device + " offers none of GREY, YUYV, MJPEG at the asked size");

  v4l2_requestbuffers req{};
  req.count = options.buffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Ioctl(cam->fd_, VIDIOC_REQBUFS, &req) < 0 || req.count < 2)
    return Status::Error(Errno(options.device + ": cannot get mmap buffers"));
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    if (Ioctl(cam->fd_, VIDIOC_QUERYBUF, &buf) < 0)
      return Status::Error(Errno(options.device + ": VIDIOC_QUERYBUF"));
    void* start = mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, cam->fd_, buf.m.offset);
    if (start == MAP_FAILED) return Status::Error(Errno(options.device + ": mmap"));
    cam->buffers_.push_back({start, buf.length});
  }
  DSLAM_RETURN_IF_ERROR(cam->Start());
  return cam;
}

Status V4l2Camera::Start() {
  for (size_t i = 0; i < buffers_.size(); ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = static_cast<uint32_t>(i);
    if (Ioctl(fd_, VIDIOC_QBUF, &buf) < 0) return Status::Error(Errno("VIDIOC_QBUF"));
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Ioctl(fd_, VIDIOC_STREAMON, &type) < 0) return Status::Error(Errno("VIDIOC_STREAMON"));
  streaming_ = true;
  return Status::Ok();
}

Result<std::optional<Frame>> V4l2Camera::Next() {
  pollfd pfd{fd_, POLLIN, 0};
  const int r = poll(&pfd, 1, timeout_ms_);
  if (r == 0) return Status::Error("camera: no frame within " + std::to_string(timeout_ms_) + " ms");
  if (r < 0 || (pfd.revents & (POLLERR | POLLHUP)))
    return Status::Error("camera went away (device error or unplugged)");
  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (Ioctl(fd_, VIDIOC_DQBUF, &buf) < 0) return Status::Error(Errno("camera: VIDIOC_DQBUF"));
  auto grey = ConvertToGrey(format_, static_cast<const uint8_t*>(buffers_[buf.index].start),
                            buf.bytesused, width_, height_, bytes_per_line_);
  Frame frame;
  frame.index = index_++;
  frame.timestamp_s = buf.timestamp.tv_sec + buf.timestamp.tv_usec * 1e-6;
  if (grey.ok()) frame.image = grey->clone();
  if (Ioctl(fd_, VIDIOC_QBUF, &buf) < 0) return Status::Error(Errno("camera: VIDIOC_QBUF"));
  if (!grey.ok()) return grey.status();
  return std::optional<Frame>(std::move(frame));
}

V4l2Camera::~V4l2Camera() {
  if (streaming_) {
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Ioctl(fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const auto& b : buffers_) munmap(b.start, b.length);
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace dslam::common
