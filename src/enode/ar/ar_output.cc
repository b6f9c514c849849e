#include "enode/ar/ar_output.h"

#include <cstdio>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::enode {

common::Status ArOutput::Open(const std::string& dir, const common::PinholeCamera& camera) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return common::Status::Error("cannot create " + dir + ": " + ec.message());
  dir_ = dir;
  camera_ = camera;
  csv_.open(dir + "/objects.csv");
  if (!csv_) return common::Status::Error("cannot write " + dir + "/objects.csv");
  csv_ << "frame,timestamp,object,owner,u,v\n";
  return common::Status::Ok();
}

common::Status ArOutput::Write(const ArFrame& frame, const std::vector<PlacedObject>& objects) {
  cv::Mat bgr;
  cv::cvtColor(frame.grey, bgr, cv::COLOR_GRAY2BGR);
  for (const auto& x : frame.points_in_map) {
    const Eigen::Vector3d p = frame.cam_from_map * x;
    if (p.z() <= 0) continue;
    const Eigen::Vector2d uv = camera_.Project(p);
    if (uv.x() < 0 || uv.y() < 0 || uv.x() >= bgr.cols - 1 || uv.y() >= bgr.rows - 1) continue;
    bgr.at<cv::Vec3b>(static_cast<int>(uv.y()), static_cast<int>(uv.x())) = cv::Vec3b(40, 220, 40);
  }
  RenderObjects(bgr, camera_, frame.cam_from_map, objects);
  for (const auto& o : objects) {
    const auto uv = ProjectObjectOrigin(camera_, frame.cam_from_map, o);
    if (!uv || o.object.removed) continue;
    char line[160];
    std::snprintf(line, sizeof(line), "%d,%.6f,%llu,%u,%.3f,%.3f\n", frame.index, frame.timestamp_s,
                  static_cast<unsigned long long>(o.object.id), o.object.owner, uv->x(), uv->y());
    csv_ << line;
  }
  char name[32];
  std::snprintf(name, sizeof(name), "/%06d.png", frame.index);
  if (!cv::imwrite(dir_ + name, bgr)) return common::Status::Error("cannot write " + dir_ + name);
  ++frames_;
  csv_.flush();
  return common::Status::Ok();
}

}  // namespace dslam::enode
