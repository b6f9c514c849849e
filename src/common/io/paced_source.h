// A recorded sequence played like a camera (enode --camera-emulate): a producer thread of
// its own reads the frames and delivers each at its recorded time (or at a fixed rate) into
// a small ring, as a driver fills its capture buffers. A consumer that falls behind loses
// the oldest frames (counted in missed()), it never slows the source down. Told to, it
// "vanishes" after N frames: Next() then fails like an unplugged camera. This is the test
// path for live mode on machines without a camera.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>

#include "common/io/live_source.h"

namespace dslam::common {

struct PacedSourceOptions {
  double fps = 0;         // delivery rate; 0 = the recorded timestamps
  int buffers = 2;        // frames held for Next(); when full, the oldest is overwritten
  int vanish_after = -1;  // after this many frames delivered, Next() fails (-1 = never)

  Status Check() const;
};

class PacedSource : public LiveSource {
 public:
  // Starts the producer thread. `options` must pass Check().
  PacedSource(std::unique_ptr<SequenceReader> recorded, PacedSourceOptions options);
  ~PacedSource() override;  // stops and joins the producer
  PacedSource(const PacedSource&) = delete;
  PacedSource& operator=(const PacedSource&) = delete;

  // Blocks until the next frame is due; nullopt at the end of the recording; an error when
  // the recording cannot be read or the source vanished.
  Result<std::optional<Frame>> Next() override;
  cv::Size image_size() const override { return size_; }
  int missed() const override;
  double fps() const override { return options_.fps; }

 private:
  void Produce();

  const std::unique_ptr<SequenceReader> recorded_;  // read by the producer thread only
  const PacedSourceOptions options_;
  const cv::Size size_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;  // with mutex_: a frame, the end, or stop
  std::deque<Frame> ring_;           // guarded by mutex_
  Status end_status_;                // guarded by mutex_: the recording's read error
  bool ended_ = false;               // guarded by mutex_: the producer has finished
  bool stop_ = false;                // guarded by mutex_: the destructor asks the producer to end
  int missed_ = 0;                   // guarded by mutex_
  int delivered_ = 0;                // the thread calling Next()
  std::thread producer_;
};

}  // namespace dslam::common
