// The live run's status on the terminal, about once a second: frames per second in (from
// the camera) and tracked, keyframes, tracking losses, merges, frames dropped and not
// recorded. On a terminal one line redrawn in place (\r); otherwise an INFO log line.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace dslam::enode {

// Running totals since the start.
struct LiveCounts {
  int delivered = 0;  // frames the camera delivered
  int dropped = 0;    // of those, not taken by tracking
  int missed = 0;     // lost at the camera before delivery
  int tracked = 0;    // frames with a pose
  int keyframes = 0;
  int lost = 0;
  int merges = 0;
  int not_recorded = 0;
};

// One status line from the totals now and `period_s` ago.
std::string FormatStatus(const LiveCounts& now, const LiveCounts& before, double period_s);

class StatusLine {
 public:
  // Starts the thread, which calls `counts` (any thread-safe reader) every period.
  StatusLine(std::function<LiveCounts()> counts, std::chrono::milliseconds period);
  ~StatusLine();  // Stop()
  StatusLine(const StatusLine&) = delete;
  StatusLine& operator=(const StatusLine&) = delete;
  void Stop();

 private:
  void Run();

  const std::function<LiveCounts()> counts_;
  const std::chrono::milliseconds period_;
  const bool tty_;
  std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;  // guarded by mutex_
  std::thread thread_;
};

}  // namespace dslam::enode
