// A test's own folder for the files it writes: DSLAM_BINARY_DIR/test_out/<name>.
#pragma once

#include <filesystem>
#include <string>

namespace dslam::testing {

// Created if missing; `fresh` empties it first.
inline std::string TestDir(const std::string& name, bool fresh = false) {
  const std::filesystem::path dir = std::filesystem::path(DSLAM_BINARY_DIR) / "test_out" / name;
  if (fresh) std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace dslam::testing
