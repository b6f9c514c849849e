#include "common/io/trajectory_io.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace dslam::common {
namespace {

bool SkipLine(const std::string& line) {
  const auto first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

// Splits on whitespace and commas.
std::vector<double> ParseNumbers(const std::string& line, bool* ok) {
  std::string clean = line;
  for (char& c : clean)
    if (c == ',') c = ' ';
  std::istringstream in(clean);
  std::vector<double> out;
  std::string token;
  *ok = true;
  while (in >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(v)) {
      *ok = false;
      return out;
    }
    out.push_back(v);
  }
  return out;
}

Status LineError(const std::string& path, int line_no, const std::string& what) {
  return Status::Error(path + ":" + std::to_string(line_no) + ": " + what);
}

}  // namespace

Result<Trajectory> ReadTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open trajectory " + path);
  Trajectory out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    bool ok = false;
    const auto v = ParseNumbers(line, &ok);
    if (!ok || v.size() != 8) return LineError(path, line_no, "expected 8 numbers (TUM format)");
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2) return LineError(path, line_no, "quaternion not unit");
    out.push_back({v[0], Rigid3d(q, Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  return out;
}

Status WriteTumTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out(path);
  if (!out) return Status::Error("cannot write " + path);
  out << "# timestamp tx ty tz qx qy qz qw (camera-to-world)\n" << std::setprecision(9);
  for (const auto& p : trajectory) {
    const auto& t = p.world_from_cam.translation;
    const auto& q = p.world_from_cam.rotation;
    out << std::fixed << std::setprecision(6) << p.timestamp_s << std::defaultfloat
        << std::setprecision(9) << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x()
        << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
  if (!out) return Status::Error("write failed: " + path);
  return Status::Ok();
}

Result<std::vector<double>> ReadTimes(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open times file " + path);
  std::vector<double> times;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    bool ok = false;
    const auto v = ParseNumbers(line, &ok);
    if (!ok || v.size() != 1) return LineError(path, line_no, "expected one timestamp");
    times.push_back(v[0]);
  }
  return times;
}

Result<Trajectory> ReadKittiPoses(const std::string& path, const std::string& times_path) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open KITTI poses " + path);
  std::vector<double> times;
  if (!times_path.empty()) {
    auto t = ReadTimes(times_path);
    if (!t.ok()) return t.status();
    times = std::move(*t);
  }
  Trajectory out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    bool ok = false;
    const auto v = ParseNumbers(line, &ok);
    if (!ok || v.size() != 12) return LineError(path, line_no, "expected 12 numbers (KITTI 3x4)");
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
    const size_t i = out.size();
    if (!times.empty() && i >= times.size())
      return Status::Error(path + ": more poses than timestamps in " + times_path);
    out.push_back({times.empty() ? static_cast<double>(i) : times[i], Rigid3d::FromMatrix(m)});
  }
  return out;
}

Result<Trajectory> ReadEurocGroundTruth(const std::string& path, const Rigid3d& body_from_cam) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open EuRoC ground truth " + path);
  Trajectory out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    bool ok = false;
    const auto v = ParseNumbers(line, &ok);
    if (!ok || v.size() < 8) return LineError(path, line_no, "expected t[ns] x y z qw qx qy qz");
    const Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const Rigid3d world_from_body(q, Eigen::Vector3d(v[1], v[2], v[3]));
    out.push_back({v[0] * 1e-9, world_from_body * body_from_cam});
  }
  return out;
}

Result<Trajectory> ReadTrajectory(const std::string& path, const std::string& format,
                                  const std::string& times_path) {
  if (format == "tum") return ReadTumTrajectory(path);
  if (format == "kitti") return ReadKittiPoses(path, times_path);
  if (format == "euroc") return ReadEurocGroundTruth(path);
  return Status::Error("unknown trajectory format '" + format + "' (tum, kitti, euroc)");
}

}  // namespace dslam::common
