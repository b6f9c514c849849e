// Deterministic sample messages for wire/net tests and benchmarks (fixed seeds).
#pragma once

#include <cstdint>

#include "common/wire/messages.h"

namespace dslam::common::testing {

// A 640x480-like keyframe: textured image, ~15% semi-dense pixels on image edges with a
// smooth inverse depth, positive variances, `features` ORB (or SIFT) features.
Keyframe MakeTestKeyframe(uint32_t node, uint32_t local, int width = 640, int height = 480,
                          int features = 300, DescriptorType type = DescriptorType::kOrb,
                          uint32_t seed = 1);
Sim3d MakeTestSim3(uint32_t seed);
PoseGraph MakeTestPoseGraph(uint32_t node, int vertices, uint32_t seed = 2);
LoopClosureCommand MakeTestLoopClosure(uint32_t node);
MergeCommand MakeTestMerge(uint32_t peer);
VirtualObject MakeTestObject(uint32_t owner);

// Fraction of pixels with inv_depth > 0.
double SemiDenseFraction(const Keyframe& keyframe);

}  // namespace dslam::common::testing
