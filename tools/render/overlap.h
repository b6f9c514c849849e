// Overlap between sequences, defined on the table top: a grid of cells (1 cm by default)
// over the table surface; a cell is "seen" by a sequence when its centre projects inside
// the image (in front of the camera) for at least one ground-truth pose, sampled every
// step_s over the duration. Occlusion by the boxes is ignored.
// overlap(X, Y) = |seen(X) and seen(Y)| / |seen(X)|: the fraction of what X saw that Y saw.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/camera/pinhole_camera.h"
#include "render/paths.h"

namespace dslam::tools {

struct OverlapOptions {
  double cell_m = 0.01;
  double duration_s = kFullDurationS;
  double step_s = 0.25;
  double table_size_x_m = 1.5;
  double table_size_y_m = 1.0;
};

std::vector<uint8_t> SeenTableCells(const SequenceSpec& sequence,
                                    const common::PinholeCamera& camera,
                                    const OverlapOptions& options);

// |x and y| / |x|; 0 when x saw nothing.
double OverlapFraction(const std::vector<uint8_t>& x, const std::vector<uint8_t>& y);

// table[i][j] = overlap(Sequences()[i], Sequences()[j]).
std::vector<std::vector<double>> OverlapTable(const common::PinholeCamera& camera,
                                              const OverlapOptions& options);
std::string FormatOverlapTable(const std::vector<std::vector<double>>& table);

}  // namespace dslam::tools
