#include "common/net/rate_limiter.h"

#include <algorithm>

namespace dslam::common {

TokenBucket::TokenBucket(double rate_per_s, double burst, Clock::time_point now)
    : rate_per_s_(rate_per_s), burst_(std::max(1.0, burst)), tokens_(burst_), last_(now) {}

bool TokenBucket::Take(Clock::time_point now) {
  if (!enabled()) return true;
  const double elapsed_s = std::chrono::duration<double>(now - last_).count();
  if (elapsed_s > 0) {
    tokens_ = std::min(burst_, tokens_ + elapsed_s * rate_per_s_);
    last_ = now;
  }
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

}  // namespace dslam::common
