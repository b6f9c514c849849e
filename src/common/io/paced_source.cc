#include "common/io/paced_source.h"

#include <chrono>

namespace dslam::common {

Status PacedSourceOptions::Check() const {
  if (!(fps >= 0))
    return Status::Error("emulated camera: the frame rate must be >= 0 (0 = recorded timestamps)");
  if (buffers < 1) return Status::Error("emulated camera: at least one buffer");
  if (vanish_after < -1)
    return Status::Error("emulated camera: vanish after -1 (never) or N >= 0 frames");
  return Status::Ok();
}

PacedSource::PacedSource(std::unique_ptr<SequenceReader> recorded, PacedSourceOptions options)
    : recorded_(std::move(recorded)), options_(options), size_(recorded_->image_size()) {
  CHECK(options_.Check().ok()) << options_.Check().message();
  producer_ = std::thread([this] { Produce(); });
}

PacedSource::~PacedSource() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  producer_.join();
}

void PacedSource::Produce() {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  double first_ts = 0;
  for (int i = 0;; ++i) {
    // Read ahead of the frame's time, as a sensor exposes before the frame is handed over.
    Result<std::optional<Frame>> next = recorded_->Next();
    std::unique_lock<std::mutex> lock(mutex_);
    if (!next.ok() || !next->has_value()) {
      if (!next.ok()) end_status_ = next.status();
      break;
    }
    Frame& frame = **next;
    if (i == 0) first_ts = frame.timestamp_s;
    const double offset_s = options_.fps > 0 ? i / options_.fps : frame.timestamp_s - first_ts;
    const Clock::time_point due = start + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(offset_s));
    // A timed wait the destructor can cut short.
    if (changed_.wait_until(lock, due, [this] { return stop_; })) break;
    if (ring_.size() >= static_cast<size_t>(options_.buffers)) {
      ring_.pop_front();
      ++missed_;
    }
    ring_.push_back(std::move(frame));
    changed_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  ended_ = true;
  changed_.notify_all();
}

Result<std::optional<Frame>> PacedSource::Next() {
  if (options_.vanish_after >= 0 && delivered_ >= options_.vanish_after)
    return Status::Error("emulated camera vanished after " + std::to_string(delivered_) +
                         " frames");
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] { return !ring_.empty() || ended_; });
  if (ring_.empty()) {
    if (!end_status_.ok()) return end_status_;
    return std::optional<Frame>();
  }
  Frame frame = std::move(ring_.front());
  ring_.pop_front();
  ++delivered_;
  return std::optional<Frame>(std::move(frame));
}

int PacedSource::missed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return missed_;
}

}  // namespace dslam::common
