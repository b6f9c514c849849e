// JSON string escaping shared by every JSON file the daemons and tools write.
#pragma once

#include <string>

namespace dslam::common {

// `s` as the inside of a JSON string: quotes, backslashes and control characters escaped.
std::string JsonEscape(const std::string& s);

}  // namespace dslam::common
