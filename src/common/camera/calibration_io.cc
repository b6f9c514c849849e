#include "common/camera/calibration_io.h"

#include <fstream>
#include <sstream>
#include <vector>

#include <opencv2/core/persistence.hpp>

namespace dslam::common {
namespace {

Result<cv::FileStorage> OpenYaml(const std::string& path) {
  std::ifstream probe(path);
  if (!probe) return Status::Error("cannot open calibration file " + path);
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Status::Error(path + ": not a readable YAML file");
    return fs;
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": YAML parse error: " + e.what());
  }
}

Result<std::vector<double>> ReadNumbers(const cv::FileNode& node, const std::string& what) {
  std::vector<double> values;
  if (node.empty()) return Status::Error("missing " + what);
  if (node.isSeq()) {
    for (const auto& item : node) {
      if (!item.isReal() && !item.isInt()) return Status::Error(what + ": non-numeric entry");
      values.push_back(static_cast<double>(item));
    }
  } else if (node.isMap()) {  // OpenCV matrix: rows, cols, data
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception& e) {
      return Status::Error(what + ": bad matrix: " + e.what());
    }
    if (m.empty()) return Status::Error(what + ": empty matrix");
    m.convertTo(m, CV_64F);
    m = m.reshape(1, 1);
    values.assign(m.begin<double>(), m.end<double>());
  } else {
    return Status::Error(what + ": expected a list or a matrix");
  }
  return values;
}

bool IsEuroc(cv::FileStorage& fs) { return !fs["intrinsics"].empty(); }

}  // namespace

Result<PinholeCamera> ReadOpenCvYaml(const std::string& path) {
  auto fs = OpenYaml(path);
  if (!fs.ok()) return fs.status();
  PinholeCamera c;
  try {
    if ((*fs)["image_width"].empty() || (*fs)["image_height"].empty())
      return Status::Error(path + ": missing image_width/image_height");
    c.width = static_cast<int>((*fs)["image_width"]);
    c.height = static_cast<int>((*fs)["image_height"]);
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": " + e.what());
  }
  auto k = ReadNumbers((*fs)["camera_matrix"], "camera_matrix");
  if (!k.ok()) return k.status().WithContext(path);
  if (k->size() != 9) return Status::Error(path + ": camera_matrix must have 9 entries");
  c.fx = (*k)[0];
  c.cx = (*k)[2];
  c.fy = (*k)[4];
  c.cy = (*k)[5];
  if (!(*fs)["distortion_coefficients"].empty()) {
    auto d = ReadNumbers((*fs)["distortion_coefficients"], "distortion_coefficients");
    if (!d.ok()) return d.status().WithContext(path);
    if (d->size() < 4 || d->size() == 6 || d->size() == 7 || d->size() > 8)
      return Status::Error(path + ": distortion_coefficients must have 4, 5 or 8 entries");
    if (d->size() == 8)
      for (size_t i = 5; i < 8; ++i)
        if ((*d)[i] != 0.0)
          return Status::Error(path + ": rational distortion (k4..k6) is not supported");
    for (size_t i = 0; i < std::min<size_t>(5, d->size()); ++i) c.distortion[i] = (*d)[i];
  }
  DSLAM_RETURN_IF_ERROR(c.Check().WithContext(path));
  return c;
}

Status WriteOpenCvYaml(const PinholeCamera& camera, const std::string& path) {
  DSLAM_RETURN_IF_ERROR(camera.Check());
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Status::Error("cannot write " + path);
    fs << "image_width" << camera.width;
    fs << "image_height" << camera.height;
    fs << "camera_matrix" << camera.CvK();
    fs << "distortion_coefficients" << camera.CvDistortion();
  } catch (const cv::Exception& e) {
    return Status::Error("cannot write " + path + ": " + e.what());
  }
  return Status::Ok();
}

Result<PinholeCamera> ReadKittiCalib(const std::string& path, int width, int height) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open calibration file " + path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("P0:", 0) != 0) continue;
    std::istringstream s(line.substr(3));
    std::vector<double> p;
    double v;
    while (s >> v) p.push_back(v);
    if (p.size() != 12) return Status::Error(path + ": P0 must have 12 numbers");
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.fx = p[0];
    c.cx = p[2];
    c.fy = p[5];
    c.cy = p[6];
    if (width <= 0 || height <= 0)
      return Status::Error(path + ": KITTI calibration needs the image size");
    DSLAM_RETURN_IF_ERROR(c.Check().WithContext(path));
    return c;
  }
  return Status::Error(path + ": no P0 line (not a KITTI calib.txt?)");
}

Result<PinholeCamera> ReadEurocSensorYaml(const std::string& path) {
  auto fs = OpenYaml(path);
  if (!fs.ok()) return fs.status();
  auto intr = ReadNumbers((*fs)["intrinsics"], "intrinsics");
  if (!intr.ok()) return intr.status().WithContext(path);
  auto res = ReadNumbers((*fs)["resolution"], "resolution");
  if (!res.ok()) return res.status().WithContext(path);
  if (intr->size() != 4 || res->size() != 2)
    return Status::Error(path + ": intrinsics needs 4 and resolution 2 numbers");
  std::string model = (*fs)["camera_model"].empty() ? "pinhole" : (std::string)(*fs)["camera_model"];
  if (model != "pinhole") return Status::Error(path + ": camera_model '" + model + "' not supported");
  PinholeCamera c;
  c.fx = (*intr)[0];
  c.fy = (*intr)[1];
  c.cx = (*intr)[2];
  c.cy = (*intr)[3];
  c.width = static_cast<int>((*res)[0]);
  c.height = static_cast<int>((*res)[1]);
  if (!(*fs)["distortion_coefficients"].empty()) {
    std::string dm = (*fs)["distortion_model"].empty() ? "radial-tangential"
                                                       : (std::string)(*fs)["distortion_model"];
    if (dm != "radial-tangential")
      return Status::Error(path + ": distortion_model '" + dm + "' not supported");
    auto d = ReadNumbers((*fs)["distortion_coefficients"], "distortion_coefficients");
    if (!d.ok()) return d.status().WithContext(path);
    if (d->size() < 4 || d->size() > 5)
      return Status::Error(path + ": distortion_coefficients must have 4 or 5 entries");
    for (size_t i = 0; i < d->size(); ++i) c.distortion[i] = (*d)[i];
  }
  DSLAM_RETURN_IF_ERROR(c.Check().WithContext(path));
  return c;
}

Result<PinholeCamera> LoadCalibration(const std::string& path, int width, int height) {
  std::ifstream in(path);
  if (!in) return Status::Error("cannot open calibration file " + path);
  std::stringstream content;
  content << in.rdbuf();
  const std::string text = content.str();
  if (text.find("P0:") != std::string::npos && text.find("camera_matrix") == std::string::npos)
    return ReadKittiCalib(path, width, height);
  auto fs = OpenYaml(path);
  if (!fs.ok()) return fs.status();
  if (IsEuroc(*fs)) return ReadEurocSensorYaml(path);
  return ReadOpenCvYaml(path);
}

}  // namespace dslam::common
