#include "enode/pipeline/input_stage.h"

#include <chrono>
#include <thread>

#include "common/core/logging.h"

namespace dslam::enode {

common::Status InputStage::Run() {
  common::Status status;
  std::optional<std::chrono::steady_clock::time_point> start;
  double first_ts = 0.0;
  while (!stop_.load()) {
    common::Result<std::optional<common::Frame>> next = reader_->Next();
    if (!next.ok()) {
      status = next.status();
      break;
    }
    if (!next->has_value()) break;
    common::Frame& f = **next;
    ++delivered_;
    if (raw_frames_) raw_frames_->OnRawFrame(f);
    if (options_.realtime && !options_.live) {
      // Pace by the recorded time stamps (a timed wait, not polling).
      if (!start) {
        start = std::chrono::steady_clock::now();
        first_ts = f.timestamp_s;
      }
      std::this_thread::sleep_until(*start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(f.timestamp_s - first_ts)));
    }
    const bool drop_when_busy = options_.realtime || options_.live;
    // Live: a frame tracking has no room for is dropped before it costs an undistortion and
    // a pyramid (CPU that tracking needs). The queue only empties meanwhile, so at worst a
    // frame is dropped that would just have fitted.
    if (options_.live && out_->size() >= out_->capacity()) {
      ++dropped_;
      if (out_->closed()) break;
      continue;
    }
    auto packet = std::make_shared<FramePacket>();
    packet->index = f.index;
    packet->timestamp_s = f.timestamp_s;
    packet->image = common::Undistort(f.image, maps_);
    if (!packet->image.isContinuous()) packet->image = packet->image.clone();
    packet->pyramid =
        std::make_shared<common::ImagePyramid>(packet->image, options_.pyramid_levels);
    if (drop_when_busy) {
      if (!out_->TryPush(std::move(packet))) {
        ++dropped_;
        if (out_->closed()) break;
      }
    } else if (!out_->Push(std::move(packet))) {
      ++dropped_;  // tracking has ended
      break;
    }
  }
  out_->Close();
  return status;
}

}  // namespace dslam::enode
