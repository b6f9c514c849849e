// --record DIR: what the camera delivered, as a TUM-layout sequence that replays with
// --format tum: DIR/rgb.txt ("# ..." header lines, then "timestamp rgb/NNNNNN.png"),
// DIR/rgb/NNNNNN.png (the raw grey frame before undistortion; NNNNNN is the source's frame
// index) and DIR/camera.yaml (the calibration, OpenCV YAML). The PNGs are written by a
// thread of its own from a bounded queue, so capture never waits for the disk; a frame
// that finds the queue full is not recorded, and counted.
#pragma once

#include <atomic>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/camera/pinhole_camera.h"
#include "common/concurrency/bounded_queue.h"
#include "common/core/status.h"
#include "enode/pipeline/input_stage.h"

namespace dslam::enode {

struct RecordStageOptions {
  std::string dir;
  std::string source;       // for the rgb.txt header, e.g. the device
  // Frames waiting for the writer: two seconds at 30 fps (about 20 MB of 640x480 grey), so
  // that a disk or a machine busy for a moment loses no frame of the recording.
  size_t queue = 64;
  int png_compression = 1;  // fast: about 5 ms per 640x480 frame

  common::Status Check() const;
};

class RecordStage : public RawFrameSink {
 public:
  // Creates the folder (refusing one that holds a recording already), writes camera.yaml and
  // the rgb.txt header, and starts the writer thread.
  static common::Result<std::unique_ptr<RecordStage>> Start(
      const RecordStageOptions& options, const common::PinholeCamera& calibration);
  ~RecordStage() override;
  RecordStage(const RecordStage&) = delete;
  RecordStage& operator=(const RecordStage&) = delete;

  // The input thread; never blocks.
  void OnRawFrame(const common::Frame& frame) override;
  // Writes what is queued, stops the thread and closes rgb.txt (once). The first write error.
  common::Status Finish();
  // Any thread.
  int recorded() const { return recorded_.load(); }
  int not_recorded() const { return not_recorded_.load(); }

 private:
  explicit RecordStage(RecordStageOptions options);
  void Run();

  const RecordStageOptions options_;
  common::BoundedQueue<common::Frame> queue_;
  std::ofstream index_;           // rgb.txt; the writer thread (Start before it, Finish after it)
  common::Status error_;          // the writer thread; read after it has ended
  std::atomic<int> recorded_{0};  // written by the writer thread
  std::atomic<int> not_recorded_{0};  // the input thread and the writer thread
  std::thread writer_;
  std::mutex finish_mutex_;  // Finish() once, from any thread
  bool finished_ = false;    // guarded by finish_mutex_
};

}  // namespace dslam::enode
