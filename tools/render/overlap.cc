#include "render/overlap.h"

#include <cmath>
#include <cstdio>

namespace dslam::tools {

std::vector<uint8_t> SeenTableCells(const SequenceSpec& sequence,
                                    const common::PinholeCamera& camera,
                                    const OverlapOptions& options) {
  const int nx = static_cast<int>(std::lround(options.table_size_x_m / options.cell_m));
  const int ny = static_cast<int>(std::lround(options.table_size_y_m / options.cell_m));
  std::vector<uint8_t> seen(static_cast<size_t>(nx) * ny, 0);
  const int steps = std::max(1, static_cast<int>(std::floor(options.duration_s / options.step_s)));
  for (int s = 0; s <= steps; ++s) {
    const double t = std::min(options.duration_s, s * options.step_s);
    const common::Rigid3d cam_from_world = WorldFromCam(sequence, t).Inverse();
    const Eigen::Matrix3d r = cam_from_world.rotation.toRotationMatrix();
    const Eigen::Vector3d& tr = cam_from_world.translation;
    for (int j = 0; j < ny; ++j) {
      const double y = -0.5 * options.table_size_y_m + (j + 0.5) * options.cell_m;
      for (int i = 0; i < nx; ++i) {
        const double x = -0.5 * options.table_size_x_m + (i + 0.5) * options.cell_m;
        const Eigen::Vector3d p = r.col(0) * x + r.col(1) * y + tr;
        if (p.z() <= 0.0) continue;
        const Eigen::Vector2d px = camera.Project(p);
        if (px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= camera.width - 0.5 &&
            px.y() <= camera.height - 0.5) {
          seen[static_cast<size_t>(j) * nx + i] = 1;
        }
      }
    }
  }
  return seen;
}

double OverlapFraction(const std::vector<uint8_t>& x, const std::vector<uint8_t>& y) {
  size_t seen = 0, both = 0;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (!x[i]) continue;
    ++seen;
    if (y[i]) ++both;
  }
  return seen == 0 ? 0.0 : static_cast<double>(both) / static_cast<double>(seen);
}

std::vector<std::vector<double>> OverlapTable(const common::PinholeCamera& camera,
                                              const OverlapOptions& options) {
  std::vector<std::vector<uint8_t>> seen;
  for (const SequenceSpec& s : Sequences()) seen.push_back(SeenTableCells(s, camera, options));
  std::vector<std::vector<double>> table(seen.size(), std::vector<double>(seen.size(), 0.0));
  for (size_t i = 0; i < seen.size(); ++i) {
    for (size_t j = 0; j < seen.size(); ++j) table[i][j] = OverlapFraction(seen[i], seen[j]);
  }
  return table;
}

std::string FormatOverlapTable(const std::vector<std::vector<double>>& table) {
  const auto& sequences = Sequences();
  std::string out = "overlap(row, column) = fraction of the table cells seen by row also seen "
                    "by column\n";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%-11s", "");
  out += buffer;
  for (const auto& s : sequences) {
    std::snprintf(buffer, sizeof(buffer), " %10s", s.name.c_str());
    out += buffer;
  }
  out += "\n";
  for (size_t i = 0; i < table.size() && i < sequences.size(); ++i) {
    std::snprintf(buffer, sizeof(buffer), "%-11s", sequences[i].name.c_str());
    out += buffer;
    for (double v : table[i]) {
      std::snprintf(buffer, sizeof(buffer), " %9.1f%%", 100.0 * v);
      out += buffer;
    }
    out += "\n";
  }
  return out;
}

}  // namespace dslam::tools
