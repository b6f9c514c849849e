#include "enode/pipeline/record_stage.h"

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "common/camera/calibration_io.h"
#include "common/core/logging.h"

namespace dslam::enode {

namespace fs = std::filesystem;

common::Status RecordStageOptions::Check() const {
  if (dir.empty()) return common::Status::Error("--record needs a folder");
  if (queue < 1) return common::Status::Error("--record: the writer queue needs room for a frame");
  if (png_compression < 0 || png_compression > 9)
    return common::Status::Error("--record: PNG compression is 0..9");
  return common::Status::Ok();
}

RecordStage::RecordStage(RecordStageOptions options)
    : options_(std::move(options)), queue_(options_.queue) {}

common::Result<std::unique_ptr<RecordStage>> RecordStage::Start(
    const RecordStageOptions& options, const common::PinholeCamera& calibration) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  const fs::path dir(options.dir);
  if (fs::exists(dir / "rgb.txt"))
    return common::Status::Error(
        "--record " + options.dir +
        " holds a recording already (rgb.txt): choose another folder or delete it");
  std::error_code ec;
  fs::create_directories(dir / "rgb", ec);
  if (ec)
    return common::Status::Error("--record: cannot create " + (dir / "rgb").string() + ": " +
                                 ec.message());
  DSLAM_RETURN_IF_ERROR(
      common::WriteOpenCvYaml(calibration, (dir / "camera.yaml").string()).WithContext("--record"));
  std::unique_ptr<RecordStage> stage(new RecordStage(options));
  stage->index_.open(dir / "rgb.txt");
  stage->index_ << "# grey images (8-bit) recorded by enode --record from " << options.source
                << "\n"
                << "# timestamp filename\n";
  stage->index_.flush();
  if (!stage->index_) {
    stage->finished_ = true;  // no thread yet, nothing recorded
    return common::Status::Error("--record: cannot write " + (dir / "rgb.txt").string());
  }
  stage->writer_ = std::thread([s = stage.get()] { s->Run(); });
  return stage;
}

RecordStage::~RecordStage() {
  if (const common::Status s = Finish(); !s.ok()) DSLAM_LOG(ERROR, "record") << s.message();
}

void RecordStage::OnRawFrame(const common::Frame& frame) {
  // cv::Mat shares the pixels: the input thread only reads them (undistortion makes a copy).
  if (!queue_.TryPush(frame)) ++not_recorded_;
}

void RecordStage::Run() {
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, options_.png_compression};
  while (std::optional<common::Frame> frame = queue_.Pop()) {
    if (!error_.ok()) {
      ++not_recorded_;
      continue;
    }
    char name[32], stamp[32];
    std::snprintf(name, sizeof(name), "rgb/%06d.png", frame->index);
    std::snprintf(stamp, sizeof(stamp), "%.6f", frame->timestamp_s);
    const std::string path = options_.dir + "/" + name;
    bool ok = false;
    try {
      ok = cv::imwrite(path, frame->image, png);
    } catch (const cv::Exception&) {
      ok = false;
    }
    // The line after the image, flushed: a recording cut short still replays.
    if (ok) {
      index_ << stamp << " " << name << "\n";
      index_.flush();
      ok = static_cast<bool>(index_);
    }
    if (!ok) {
      error_ = common::Status::Error("--record: cannot write " + path +
                                     " (disk full?); recording stopped");
      DSLAM_LOG(ERROR, "record") << error_.message() << ", SLAM carries on";
      ++not_recorded_;
      continue;
    }
    ++recorded_;
  }
}

common::Status RecordStage::Finish() {
  std::lock_guard<std::mutex> lock(finish_mutex_);
  if (finished_) return error_;
  finished_ = true;
  queue_.Close();
  if (writer_.joinable()) writer_.join();
  index_.close();
  if (error_.ok() && !index_)
    error_ = common::Status::Error("--record: cannot write " + options_.dir + "/rgb.txt");
  DSLAM_LOG(INFO, "record") << recorded_.load() << " frames recorded in " << options_.dir
                            << (not_recorded_.load() > 0
                                    ? ", " + std::to_string(not_recorded_.load()) +
                                          " not recorded (the writer fell behind or failed)"
                                    : std::string());
  return error_;
}

}  // namespace dslam::enode
