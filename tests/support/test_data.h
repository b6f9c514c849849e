// Where tests find the real recorded sequences (../shared/data next to the project, or
// $DSLAM_SHARED_DATA). Tests that need them skip, saying why, when they are absent.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

namespace dslam::testing {

inline std::string SharedDataDir() {
  if (const char* env = std::getenv("DSLAM_SHARED_DATA")) return env;
  return DSLAM_SOURCE_DIR "/../shared/data";
}

inline bool HasSharedData(const std::string& sequence) {
  return std::filesystem::exists(SharedDataDir() + "/" + sequence);
}

}  // namespace dslam::testing

#define DSLAM_REQUIRE_SHARED_DATA(sequence)                                              \
  do {                                                                                   \
    if (!::dslam::testing::HasSharedData(sequence))                                      \
      GTEST_SKIP() << "recorded sequence " << (sequence) << " not found in "             \
                   << ::dslam::testing::SharedDataDir() << " (set DSLAM_SHARED_DATA)";   \
  } while (0)
