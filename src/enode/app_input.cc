#include "enode/app_input.h"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <thread>
#include <utility>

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

namespace {

// The sequence a replay reads (dataset or emulated camera, first/last/stride).
common::SequenceOptions ReplaySequence(const AppOptions& options) {
  common::SequenceOptions sequence;
  sequence.format = options.format;
  sequence.path = ReplayFolder(options);
  sequence.first = options.first;
  sequence.last = options.last;
  sequence.stride = options.stride;
  return sequence;
}

}  // namespace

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

namespace {

// The frames the lens self-calibration read ahead, then the rest of the replay: the pipeline
// sees the same frames, decoded once. A read error met ahead comes at its place.
class ReadAhead : public common::SequenceReader {
 public:
  ReadAhead(std::unique_ptr<common::SequenceReader> reader, std::deque<common::Frame> ahead,
            common::Status error)
      : reader_(std::move(reader)), ahead_(std::move(ahead)), error_(std::move(error)) {}
  common::Result<std::optional<common::Frame>> Next() override {
    if (!ahead_.empty()) {
      common::Frame f = std::move(ahead_.front());
      ahead_.pop_front();
      return std::optional<common::Frame>(std::move(f));
    }
    if (!error_.ok()) return std::exchange(error_, common::Status::Ok());
    return reader_->Next();
  }
  int size() const override { return reader_->size(); }
  cv::Size image_size() const override { return reader_->image_size(); }

 private:
  std::unique_ptr<common::SequenceReader> reader_;
  std::deque<common::Frame> ahead_;
  common::Status error_;
};

}  // namespace

LensSelfCalibrationResult CalibrateLens(const AppOptions& options, const common::PinholeCamera& camera,
                                        AppInput* source) {
  const common::UndistortMaps maps = common::MakeUndistortMaps(camera);
  LensSelfCalibration lens(camera.Undistorted(), options.lens);
  // A thread of its own decodes the next frame while this one is measured; closing the
  // queue stops it. A frame that cannot be read or used ends the pass with the frames before
  // it (the pipeline meets that frame on its own).
  common::BoundedQueue<common::Frame> frames(2);
  common::Status read_error;
  std::optional<common::Frame> unsent;  // read when the queue closed
  std::thread read([&] {
    for (int n = 0; n < options.lens.max_frames; ++n) {
      common::Result<std::optional<common::Frame>> frame = source->reader->Next();
      if (!frame.ok()) read_error = frame.status();
      if (!frame.ok() || !frame->has_value()) break;
      if (!frames.Push(**frame)) {
        unsent = std::move(**frame);
        break;
      }
    }
    frames.Close();
  });
  std::deque<common::Frame> ahead;
  common::Status unusable;
  while (!lens.Done() && unusable.ok()) {
    std::optional<common::Frame> frame = frames.Pop();
    if (!frame) break;
    unusable = lens.Add(common::Undistort(frame->image, maps));
    ahead.push_back(std::move(*frame));
  }
  frames.Close();
  read.join();
  while (std::optional<common::Frame> frame = frames.Pop()) ahead.push_back(std::move(*frame));
  if (unsent) ahead.push_back(std::move(*unsent));
  LensSelfCalibrationResult result = lens.Solve();
  if (!read_error.ok() || !unusable.ok())
    result.message += " (read stopped early: " + (read_error.ok() ? unusable : read_error).message() + ")";
  source->reader = std::make_unique<ReadAhead>(std::move(source->reader), std::move(ahead), read_error);
  return result;
}

}  // namespace dslam::enode
