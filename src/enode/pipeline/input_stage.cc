#include "enode/pipeline/input_stage.h"

#include <chrono>
#include <thread>

#include "common/core/logging.h"

namespace dslam::enode {

common::Status InputStage::Run() {
  common::Status status;
  std::optional<std::chrono::steady_clock::time_point> start;
  double first_ts = 0.0;
  while (true) {
    common::Result<std::optional<common::Frame>> next = reader_->Next();
    if (!next.ok()) {
      status = next.status();
      break;
    }
    if (!next->has_value()) break;
    common::Frame& f = **next;
    if (options_.realtime) {
      // Pace by the recorded time stamps (a timed wait, not polling).
      if (!start) {
        start = std::chrono::steady_clock::now();
        first_ts = f.timestamp_s;
      }
      std::this_thread::sleep_until(*start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                 std::chrono::duration<double>(f.timestamp_s - first_ts)));
    }
    auto packet = std::make_shared<FramePacket>();
    packet->index = f.index;
    packet->timestamp_s = f.timestamp_s;
    packet->image = common::Undistort(f.image, maps_);
    if (!packet->image.isContinuous()) packet->image = packet->image.clone();
    packet->pyramid = std::make_shared<common::ImagePyramid>(packet->image, options_.pyramid_levels);
    if (options_.realtime) {
      if (!out_->TryPush(std::move(packet))) {
        if (out_->closed()) break;
        ++dropped_;
      }
    } else if (!out_->Push(std::move(packet))) {
      break;
    }
  }
  out_->Close();
  return status;
}

}  // namespace dslam::enode
