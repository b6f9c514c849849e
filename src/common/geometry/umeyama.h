// Least-squares alignment of corresponding point sets (Umeyama 1991).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/geometry/sim3.h"

namespace dslam::common {

// Returns dst_from_src minimising sum |dst_i - T * src_i|^2. With estimate_scale = false the
// scale is 1 (SE(3) alignment). Needs at least 3 non-collinear pairs.
Result<Sim3d> AlignUmeyama(const std::vector<Eigen::Vector3d>& src,
                           const std::vector<Eigen::Vector3d>& dst, bool estimate_scale);

// The same with a weight per pair: minimises sum w_i |dst_i - T * src_i|^2 (w_i >= 0, e.g.
// the inverse variance of the pair's error). Equal weights give AlignUmeyama's answer.
Result<Sim3d> AlignUmeyamaWeighted(const std::vector<Eigen::Vector3d>& src,
                                   const std::vector<Eigen::Vector3d>& dst,
                                   const std::vector<double>& weights, bool estimate_scale);

}  // namespace dslam::common
