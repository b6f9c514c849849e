// Replay of recorded sequences: TUM (rgb.txt + images), EuRoC (mav0/cam0/data.csv),
// KITTI odometry (image_0/ + times.txt), a plain image folder (sorted by name), and a video
// file. Frames come out grey (CV_8UC1) with their timestamp, in order.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::common {

struct Frame {
  int index = 0;             // position in the sequence (after --first; gaps under a stride)
  double timestamp_s = 0.0;  // recorded time
  cv::Mat image;             // CV_8UC1
};

struct SequenceOptions {
  std::string format;  // tum | euroc | kitti | folder | video
  std::string path;
  int first = 0;   // first frame index to deliver
  int last = -1;   // last frame index (inclusive); -1 = to the end
  // Every stride-th frame from `first` on (timestamps kept): a lower frame rate, i.e.
  // faster motion per frame. Frame::index stays the position after `first`.
  int stride = 1;
  double folder_fps = 30.0;  // timestamps for image folders
};

class SequenceReader {
 public:
  virtual ~SequenceReader() = default;
  // Next frame; nullopt at the end. A frame that cannot be read is an error.
  virtual Result<std::optional<Frame>> Next() = 0;
  // Number of frames to deliver, if known (-1 otherwise).
  virtual int size() const = 0;
  // Size of the images (read from the first frame).
  virtual cv::Size image_size() const = 0;
};

Result<std::unique_ptr<SequenceReader>> OpenSequence(const SequenceOptions& options);

}  // namespace dslam::common
