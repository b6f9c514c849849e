// Top-down plot of an aligned estimate against ground truth with error segments (as in the
// seed's Figure 10), written as PNG.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/eval/trajectory_eval.h"

namespace dslam::common {

// Projects onto the ground-truth plane of largest extent (the two principal axes).
Status PlotTrajectories(const std::vector<PosePair>& aligned_pairs, const std::string& title,
                        const std::string& png_path, int size_px = 800);

}  // namespace dslam::common
