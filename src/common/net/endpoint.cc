#include "common/net/endpoint.h"

#include <cstdlib>

namespace dslam::common {

Result<HostPort> ParseHostPort(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos) return Status::Error("'" + text + "' is not host:port");
  HostPort out;
  out.host = text.substr(0, colon);
  if (out.host.size() >= 2 && out.host.front() == '[' && out.host.back() == ']')
    out.host = out.host.substr(1, out.host.size() - 2);
  if (out.host.empty()) out.host = "0.0.0.0";
  const std::string port = text.substr(colon + 1);
  char* end = nullptr;
  const long value = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || value < 0 || value > 65535)
    return Status::Error("'" + text + "': port must be 0..65535");
  out.port = static_cast<uint16_t>(value);
  return out;
}

}  // namespace dslam::common
