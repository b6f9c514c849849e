// Token bucket for the per-connection message rate cap: `rate_per_s` tokens per second,
// at most `burst` stored; each received frame takes one. Pure (the caller passes the time),
// used on one connection's strand only.
#pragma once

#include <chrono>

namespace dslam::common {

class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;
  // rate_per_s <= 0 disables the limit (Take always succeeds).
  TokenBucket(double rate_per_s, double burst, Clock::time_point now = Clock::now());
  bool Take(Clock::time_point now = Clock::now());
  bool enabled() const { return rate_per_s_ > 0; }

 private:
  double rate_per_s_;
  double burst_;
  double tokens_;
  Clock::time_point last_;
};

}  // namespace dslam::common
