// "host:port" strings of the command line and of Hello.listen_address.
#pragma once

#include <cstdint>
#include <string>

#include "common/core/status.h"

namespace dslam::common {

struct HostPort {
  std::string host;
  uint16_t port = 0;
  std::string ToString() const { return host + ":" + std::to_string(port); }
};

// Accepts "host:port", "[v6]:port" and ":port" (host 0.0.0.0). Port 0 is allowed (ephemeral).
Result<HostPort> ParseHostPort(const std::string& text);

}  // namespace dslam::common
