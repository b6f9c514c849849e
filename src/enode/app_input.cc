#include "enode/app_input.h"

#include <cstdio>
#include <filesystem>
#include <thread>

#include "common/concurrency/bounded_queue.h"
#include "common/io/paced_source.h"
#include "common/io/v4l2_camera.h"

namespace dslam::enode {

common::Status ParseImageSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char end = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &w, &h, &end) != 2 || w <= 0 || h <= 0)
    return common::Status::Error("--camera-size '" + text +
                                 "': expected WIDTHxHEIGHT, e.g. 640x480");
  *width = w;
  *height = h;
  return common::Status::Ok();
}

const std::string& ReplayFolder(const AppOptions& options) {
  return !options.camera_emulate.empty() ? options.camera_emulate : options.dataset;
}

std::string DatasetCalibration(const std::string& dataset, const std::string& format) {
  if (dataset.empty()) return "";
  const std::filesystem::path root(dataset);
  const std::filesystem::path file = format == "kitti"   ? root / "calib.txt"
                                     : format == "euroc" ? root / "mav0" / "cam0" / "sensor.yaml"
                                                         : root / "camera.yaml";
  std::error_code ec;
  return std::filesystem::is_regular_file(file, ec) ? file.string() : "";
}

common::SequenceOptions ReplaySequence(const AppOptions& options) {
  common::SequenceOptions sequence;
  sequence.format = options.format;
  sequence.path = ReplayFolder(options);
  sequence.first = options.first;
  sequence.last = options.last;
  sequence.stride = options.stride;
  return sequence;
}

common::Result<AppInput> OpenAppInput(const AppOptions& options) {
  AppInput input;
  if (!options.camera.empty()) {
    common::V4l2Options v4l2;
    v4l2.device = options.camera;
    DSLAM_RETURN_IF_ERROR(ParseImageSize(options.camera_size, &v4l2.width, &v4l2.height));
    v4l2.fps = options.camera_fps;
    auto camera = common::V4l2Camera::Open(v4l2);
    if (!camera.ok()) return camera.status();
    input.live = camera->get();
    input.reader = std::move(camera).value();
    input.name = options.camera;
    return input;
  }
  const std::string& path = ReplayFolder(options);
  auto reader = common::OpenSequence(ReplaySequence(options));
  if (!reader.ok()) return reader.status();
  input.name = path;
  if (options.camera_emulate.empty()) {
    input.reader = std::move(reader).value();
    return input;
  }
  common::PacedSourceOptions paced;
  paced.fps = options.camera_emulate_fps;
  paced.vanish_after = options.camera_emulate_vanish_after;
  DSLAM_RETURN_IF_ERROR(paced.Check());
  auto source = std::make_unique<common::PacedSource>(std::move(reader).value(), paced);
  input.live = source.get();
  input.reader = std::move(source);
  input.name = path + " (emulated)";
  return input;
}

LensSelfCalibrationResult CalibrateLens(const AppOptions& options, const common::PinholeCamera& camera) {
  LensSelfCalibrationResult result;
  auto reader = common::OpenSequence(ReplaySequence(options));
  if (!reader.ok()) {
    result.message = "cannot read the sequence again: " + reader.message();
    return result;
  }
  const common::UndistortMaps maps = common::MakeUndistortMaps(camera);
  LensSelfCalibration lens(camera.Undistorted(), options.lens);
  // A thread of its own decodes and undistorts the next frame while the corners of this one
  // are tracked; closing the queue stops it early. A frame that cannot be read or used ends
  // the pass with the frames before it (the pipeline meets that frame on its own).
  common::BoundedQueue<cv::Mat> images(2);
  common::Status stopped;
  std::thread read([&] {
    for (int n = 0; n < options.lens.max_frames; ++n) {
      common::Result<std::optional<common::Frame>> frame = (*reader)->Next();
      if (!frame.ok()) stopped = frame.status();
      if (!frame.ok() || !frame->has_value() || !images.Push(common::Undistort((*frame)->image, maps)))
        break;
    }
    images.Close();
  });
  while (!lens.Done() && stopped.ok()) {
    std::optional<cv::Mat> image = images.Pop();
    if (!image) break;
    if (const common::Status s = lens.Add(*image); !s.ok()) stopped = s;
  }
  images.Close();
  read.join();
  result = lens.Solve();
  if (!stopped.ok()) result.message += " (read stopped early: " + stopped.message() + ")";
  return result;
}

}  // namespace dslam::enode
