#include "enode/pipeline/status_line.h"

#include <unistd.h>

#include <cstdio>
#include <sstream>

#include "common/core/logging.h"

namespace dslam::enode {

std::string FormatStatus(const LiveCounts& now, const LiveCounts& before, double period_s) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  const double per_s = period_s > 0 ? 1.0 / period_s : 0.0;
  s << "live: " << (now.delivered - before.delivered) * per_s << " fps in, "
    << (now.tracked - before.tracked) * per_s << " fps tracked, " << now.keyframes << " keyframes, "
    << now.lost << " lost, " << now.merges << " merges, " << now.dropped << " dropped";
  if (now.missed > 0) s << ", " << now.missed << " missed by the camera";
  if (now.not_recorded > 0) s << ", " << now.not_recorded << " not recorded";
  return s.str();
}

StatusLine::StatusLine(std::function<LiveCounts()> counts, std::chrono::milliseconds period)
    : counts_(std::move(counts)), period_(period), tty_(isatty(STDERR_FILENO) == 1) {
  thread_ = std::thread([this] { Run(); });
}

StatusLine::~StatusLine() { Stop(); }

void StatusLine::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void StatusLine::Run() {
  using Clock = std::chrono::steady_clock;
  LiveCounts before = counts_();
  Clock::time_point last = Clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_cv_.wait_until(lock, last + period_, [this] { return stop_; })) {
    const LiveCounts now = counts_();
    const Clock::time_point t = Clock::now();
    const std::string line =
        FormatStatus(now, before, std::chrono::duration<double>(t - last).count());
    if (tty_) {
      // Cleared and redrawn in place; the cursor goes back to the line's start, so a log
      // line printed meanwhile overwrites it rather than starting after it.
      std::fprintf(stderr, "\r\033[K%s\r", line.c_str());
      std::fflush(stderr);
    } else {
      DSLAM_LOG(INFO, "live") << line;
    }
    before = now;
    last = t;
  }
  if (tty_) std::fprintf(stderr, "\r\033[K");
}

}  // namespace dslam::enode
