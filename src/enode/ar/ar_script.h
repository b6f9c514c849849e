// AR scripts place and remove objects at given times, for demos and headless tests.
// One command per line ('#' starts a comment):
//   place TIME_S U V [SIZE]   cube on the surface under pixel (U, V); SIZE = edge length
//                             relative to the surface depth (default 0.15)
//   remove TIME_S N           removes this node's N-th placed object (0-based)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::enode {

struct ArCommand {
  enum class Kind { kPlace, kRemove } kind = Kind::kPlace;
  double time_s = 0;
  double u = 0, v = 0;
  std::optional<double> size_rel;
  int index = 0;  // for kRemove
};

common::Result<std::vector<ArCommand>> ParseArScript(const std::string& text);
common::Result<std::vector<ArCommand>> ReadArScript(const std::string& path);

}  // namespace dslam::enode
