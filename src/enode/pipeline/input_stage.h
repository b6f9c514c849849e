// The input thread: reads the sequence, undistorts each frame, builds its image pyramid and
// hands it to tracking. As fast as possible (blocking push: backpressure); with realtime,
// paced by the recorded timestamps and dropping frames tracking is not ready for; live (a
// camera, on its own clock): not paced here, and dropping frames tracking is not ready for.
#pragma once

#include <atomic>
#include <memory>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "common/io/sequence_reader.h"
#include "enode/pipeline/messages.h"

namespace dslam::enode {

struct InputStageOptions {
  int pyramid_levels = 5;
  bool realtime = false;
  bool live = false;
};

// Gets every frame the source delivered, before undistortion (--record). Called on the
// input thread: must not block.
class RawFrameSink {
 public:
  virtual ~RawFrameSink() = default;
  virtual void OnRawFrame(const common::Frame& frame) = 0;
};

class InputStage {
 public:
  InputStage(std::unique_ptr<common::SequenceReader> reader, const common::PinholeCamera& camera,
             InputStageOptions options, common::BoundedQueue<FramePtr>* out,
             RawFrameSink* raw_frames = nullptr)
      : reader_(std::move(reader)),
        maps_(common::MakeUndistortMaps(camera)),
        options_(options),
        out_(out),
        raw_frames_(raw_frames) {}

  // Until the sequence ends, a frame fails to read, `out` is closed or a stop is requested;
  // then closes `out`. Returns the read error, if any.
  common::Status Run();
  // Any thread (the stop-signal listener): Run() reads no frame after this one.
  void RequestStop() { stop_.store(true); }
  bool stop_requested() const { return stop_.load(); }
  // Any thread: frames the source delivered, and those of them tracking was not ready for
  // (realtime and live only). Every delivered frame is either dropped or reaches tracking.
  int delivered() const { return delivered_.load(); }
  int dropped() const { return dropped_.load(); }

 private:
  std::unique_ptr<common::SequenceReader> reader_;
  common::UndistortMaps maps_;
  InputStageOptions options_;
  common::BoundedQueue<FramePtr>* out_;
  RawFrameSink* raw_frames_;
  std::atomic<bool> stop_{false};
  std::atomic<int> delivered_{0};  // written by the input thread
  std::atomic<int> dropped_{0};    // written by the input thread
};

}  // namespace dslam::enode
