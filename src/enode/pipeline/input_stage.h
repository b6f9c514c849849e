// The input thread: reads the sequence, undistorts each frame, builds its image pyramid and
// hands it to tracking. As fast as possible (blocking push: backpressure) or, with
// realtime, paced by the recorded timestamps and dropping frames tracking is not ready for.
#pragma once

#include <memory>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "common/io/sequence_reader.h"
#include "enode/pipeline/messages.h"

namespace dslam::enode {

struct InputStageOptions {
  int pyramid_levels = 5;
  bool realtime = false;
};

class InputStage {
 public:
  InputStage(std::unique_ptr<common::SequenceReader> reader, const common::PinholeCamera& camera,
             InputStageOptions options, common::BoundedQueue<FramePtr>* out)
      : reader_(std::move(reader)), maps_(common::MakeUndistortMaps(camera)),
        options_(options), out_(out) {}

  // Until the sequence ends, a frame fails to read or `out` is closed; then closes `out`.
  // Returns the read error, if any.
  common::Status Run();
  int dropped() const { return dropped_; }

 private:
  std::unique_ptr<common::SequenceReader> reader_;
  common::UndistortMaps maps_;
  InputStageOptions options_;
  common::BoundedQueue<FramePtr>* out_;
  int dropped_ = 0;
};

}  // namespace dslam::enode
