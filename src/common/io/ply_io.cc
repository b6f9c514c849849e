#include "common/io/ply_io.h"

#include <cstring>
#include <fstream>
#include <sstream>

namespace dslam::common {

Status WritePly(const std::vector<ColoredPoint>& points, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return Status::Error("cannot write " + path);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (const auto& p : points) {
    out.write(reinterpret_cast<const char*>(p.position.data()), 3 * sizeof(float));
    const uint8_t rgb[3] = {p.r, p.g, p.b};
    out.write(reinterpret_cast<const char*>(rgb), 3);
  }
  if (!out) return Status::Error("write failed: " + path);
  return Status::Ok();
}

Result<std::vector<ColoredPoint>> ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error("cannot open " + path);
  std::string line;
  size_t count = 0;
  bool binary = false;
  int props = 0;
  while (std::getline(in, line)) {
    if (line == "end_header") break;
    std::istringstream s(line);
    std::string word;
    s >> word;
    if (word == "format") {
      std::string f;
      s >> f;
      binary = (f == "binary_little_endian");
    } else if (word == "element") {
      std::string name;
      s >> name >> count;
    } else if (word == "property") {
      ++props;
    }
  }
  if (line != "end_header") return Status::Error(path + ": no PLY header end");
  if (!binary || props != 6) return Status::Error(path + ": only this writer's PLY layout is read");
  std::vector<ColoredPoint> points(count);
  for (auto& p : points) {
    in.read(reinterpret_cast<char*>(p.position.data()), 3 * sizeof(float));
    uint8_t rgb[3];
    in.read(reinterpret_cast<char*>(rgb), 3);
    p.r = rgb[0];
    p.g = rgb[1];
    p.b = rgb[2];
  }
  if (!in) return Status::Error(path + ": truncated PLY file");
  return points;
}

}  // namespace dslam::common
