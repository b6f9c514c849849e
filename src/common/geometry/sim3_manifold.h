// Ceres parameterisation of a Sim(3) pose as one block of 8 doubles
// [qx qy qz qw tx ty tz log_scale] with 7 degrees of freedom (quaternion manifold x R^4).
// Only optimisation code includes this header; module interfaces see Sim3d.
#pragma once

#include <array>

#include <ceres/manifold.h>

#include "common/geometry/sim3.h"

namespace dslam::common {

using Sim3Params = std::array<double, 8>;

Sim3Params ToParams(const Sim3d& s);
Sim3d FromParams(const double* p);
// Caller (ceres::Problem) takes ownership.
ceres::Manifold* NewSim3Manifold();

}  // namespace dslam::common
