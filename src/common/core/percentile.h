// One definition of a sample's percentile for every statistic the tools and daemons print
// (stats.json timings and bytes, wirestats, the inspector's colour ranges, the mnode's
// match and decision times): the nearest rank on 0..n-1, q * (n - 1) rounded.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace dslam::common {

// q in [0, 1] (clamped); 0 for an empty sample. Takes a copy: selects in O(n), no sort.
template <typename T>
T Percentile(std::vector<T> values, double q) {
  if (values.empty()) return T{};
  q = std::clamp(q, 0.0, 1.0);
  const size_t k = std::min(values.size() - 1,
                            static_cast<size_t>(q * static_cast<double>(values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace dslam::common
