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
    return Status::Error(Errno(options.device + " is not a V4L2 camera"));
  if (!(cap.capabilities & V4L2_CAP_VIDEO_CAPTURE) || !(cap.capabilities & V4L2_CAP_STREAMING))
    return Status::Error(options.device + " cannot capture video by streaming");

  const std::string asked = std::to_string(options.width) + "x" + std::to_string(options.height);
  const std::pair<uint32_t, PixelFormat> preferred[] = {{V4L2_PIX_FMT_GREY, PixelFormat::kGrey},
                                                        {V4L2_PIX_FMT_YUYV, PixelFormat::kYuyv},
                                                        {V4L2_PIX_FMT_MJPEG, PixelFormat::kMjpeg}};
  bool negotiated = false;
  std::string offered;  // sizes the driver answered instead of the asked one
  for (const auto& [fourcc, format] : preferred) {
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = options.width;
    fmt.fmt.pix.height = options.height;
    fmt.fmt.pix.pixelformat = fourcc;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (Ioctl(cam->fd_, VIDIOC_S_FMT, &fmt) < 0 || fmt.fmt.pix.pixelformat != fourcc) continue;
    // S_FMT adjusts the size to the nearest the camera has: calibration and SLAM need the
    // asked one.
    if (static_cast<int>(fmt.fmt.pix.width) != options.width ||
        static_cast<int>(fmt.fmt.pix.height) != options.height) {
      const std::string size =
          std::to_string(fmt.fmt.pix.width) + "x" + std::to_string(fmt.fmt.pix.height);
      if (offered.find(size) == std::string::npos)
        offered += (offered.empty() ? "" : " or ") + size;
      continue;
    }
    cam->width_ = static_cast<int>(fmt.fmt.pix.width);
    cam->height_ = static_cast<int>(fmt.fmt.pix.height);
    cam->bytes_per_line_ = static_cast<int>(fmt.fmt.pix.bytesperline);
    cam->format_ = format;
    negotiated = true;
    break;
  }
  if (!negotiated && !offered.empty())
    return Status::Error("camera " + options.device + " offers " + offered + ", not the asked " +
                         asked);
  if (!negotiated)
    return Status::Error("camera " + options.device + " offers none of GREY, YUYV, MJPEG at " +
                         asked);

  // The frame rate: asked when the driver lets us (V4L2_CAP_TIMEPERFRAME); it answers with
  // the nearest it has.
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Ioctl(cam->fd_, VIDIOC_G_PARM, &parm) == 0) {
    if (options.fps > 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      parm.parm.capture.timeperframe.numerator = 1000;
      parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(options.fps * 1000 + 0.5);
      if (Ioctl(cam->fd_, VIDIOC_S_PARM, &parm) < 0)
        return Status::Error(
            Errno("camera " + options.device + ": cannot set the frame rate (VIDIOC_S_PARM)"));
    }
    const v4l2_fract& t = parm.parm.capture.timeperframe;
    if (t.numerator > 0 && t.denominator > 0)
      cam->fps_ = static_cast<double>(t.denominator) / t.numerator;
  }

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
    void* start =
        mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, cam->fd_, buf.m.offset);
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
  // A frame that does not decode (a torn MJPEG frame happens) is skipped and counted as
  // missed; only a run of them is an error.
  constexpr int kMaxUndecodable = 30;
  for (int undecodable = 0;;) {
    pollfd pfd{fd_, POLLIN, 0};
    int r;
    do {
      r = poll(&pfd, 1, timeout_ms_);
    } while (r < 0 && errno == EINTR);
    if (r == 0) return Status::Error("no frame within " + std::to_string(timeout_ms_) + " ms");
    if (r < 0) return Status::Error(Errno("poll"));
    if (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))
      return Status::Error("device error or unplugged");
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (Ioctl(fd_, VIDIOC_DQBUF, &buf) < 0) return Status::Error(Errno("VIDIOC_DQBUF"));
    // Gaps in the driver's sequence numbers are frames it dropped for want of a free buffer.
    if (last_sequence_ && buf.sequence > *last_sequence_ + 1)
      missed_ += static_cast<int>(buf.sequence - *last_sequence_ - 1);
    last_sequence_ = buf.sequence;
    auto grey = ConvertToGrey(format_, static_cast<const uint8_t*>(buffers_[buf.index].start),
                              buf.bytesused, width_, height_, bytes_per_line_);
    Frame frame;
    if (grey.ok()) frame.image = grey->clone();
    if (Ioctl(fd_, VIDIOC_QBUF, &buf) < 0) return Status::Error(Errno("VIDIOC_QBUF"));
    if (!grey.ok()) {
      ++missed_;
      if (++undecodable >= kMaxUndecodable)
        return Status::Error(std::to_string(undecodable) +
                             " frames in a row do not decode: " + grey.message());
      continue;
    }
    frame.index = index_++;
    frame.timestamp_s = buf.timestamp.tv_sec + buf.timestamp.tv_usec * 1e-6;
    return std::optional<Frame>(std::move(frame));
  }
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
