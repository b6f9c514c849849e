// The enode's live input path without a camera: the input stage drops (and counts) the
// frames a slow tracker is not ready for instead of queueing them, every delivered frame is
// accounted for, a stop request ends it; --record writes a TUM sequence that reads back
// frame for frame; the status line says what the user needs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "common/camera/calibration_io.h"
#include "common/io/paced_source.h"
#include "enode/pipeline/input_stage.h"
#include "enode/pipeline/record_stage.h"
#include "enode/pipeline/status_line.h"
#include "support/pinhole.h"

namespace dslam::enode {
namespace {

namespace fs = std::filesystem;

common::PinholeCamera SmallCamera() { return testing::CentredPinhole(64, 48, 50); }

// `n` textured 64x48 frames at 30 fps (timestamps from 10 s).
class FakeSequence : public common::SequenceReader {
 public:
  explicit FakeSequence(int n) : n_(n) {}
  common::Result<std::optional<common::Frame>> Next() override {
    if (next_ >= n_) return std::optional<common::Frame>();
    common::Frame f;
    f.index = next_;
    f.timestamp_s = 10.0 + next_ / 30.0;
    f.image = cv::Mat(48, 64, CV_8UC1);
    cv::randu(f.image, 0, 255);
    ++next_;
    return std::optional<common::Frame>(std::move(f));
  }
  int size() const override { return n_; }
  cv::Size image_size() const override { return {64, 48}; }

 private:
  int n_;
  int next_ = 0;
};

// Collects what the input thread hands over (the raw frames).
class RawFrames : public RawFrameSink {
 public:
  void OnRawFrame(const common::Frame& frame) override { indices.push_back(frame.index); }
  std::vector<int> indices;
};

TEST(LiveInput, SlowTrackingMakesTheInputDropFramesNotQueueThem) {
  common::PacedSourceOptions paced;
  paced.fps = 300;
  paced.buffers = 100;  // the source loses nothing: every frame reaches the input stage
  auto source = std::make_unique<common::PacedSource>(std::make_unique<FakeSequence>(90), paced);
  common::BoundedQueue<FramePtr> frames(2);
  InputStageOptions options;
  options.pyramid_levels = 3;
  options.live = true;
  RawFrames raw;
  InputStage input(std::move(source), SmallCamera(), options, &frames, &raw);
  common::Status status;
  std::thread thread([&] { status = input.Run(); });
  // A tracker that needs 30 ms per frame, ten times the frame period.
  int tracked = 0;
  while (std::optional<FramePtr> f = frames.Pop()) {
    ++tracked;
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  thread.join();
  EXPECT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(input.delivered(), 90);
  EXPECT_GT(input.dropped(), 0);
  EXPECT_EQ(tracked + input.dropped(), input.delivered());
  EXPECT_EQ(raw.indices.size(), 90u);  // the recording sees every delivered frame
}

TEST(LiveInput, AStopRequestEndsTheInputAndClosesTheQueue) {
  common::PacedSourceOptions paced;
  paced.fps = 200;
  auto source =
      std::make_unique<common::PacedSource>(std::make_unique<FakeSequence>(100000), paced);
  common::BoundedQueue<FramePtr> frames(2);
  InputStageOptions options;
  options.pyramid_levels = 3;
  options.live = true;
  InputStage input(std::move(source), SmallCamera(), options, &frames);
  common::Status status;
  std::thread thread([&] { status = input.Run(); });
  int tracked = 0;
  while (std::optional<FramePtr> f = frames.Pop()) {
    if (++tracked == 5) input.RequestStop();
  }
  thread.join();
  EXPECT_TRUE(status.ok());
  EXPECT_TRUE(input.stop_requested());
  EXPECT_LT(input.delivered(), 100000);
  EXPECT_EQ(tracked + input.dropped(), input.delivered());
}

TEST(LiveInput, ARecordingReadsBackFrameForFrame) {
  const fs::path dir = fs::temp_directory_path() / ("dslam_record_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  RecordStageOptions options;
  options.dir = dir.string();
  options.source = "test";
  common::PinholeCamera camera = SmallCamera();
  camera.distortion = {0.1, -0.02, 0, 0, 0};
  auto started = RecordStage::Start(options, camera);
  ASSERT_TRUE(started.ok()) << started.message();
  RecordStage& record = **started;
  FakeSequence seq(12);
  std::vector<common::Frame> written;
  while (true) {
    auto f = seq.Next();
    ASSERT_TRUE(f.ok());
    if (!f->has_value()) break;
    record.OnRawFrame(**f);
    written.push_back(**f);
  }
  ASSERT_TRUE(record.Finish().ok());
  EXPECT_EQ(record.recorded() + record.not_recorded(), 12);

  auto calib = common::ReadOpenCvYaml((dir / "camera.yaml").string());
  ASSERT_TRUE(calib.ok()) << calib.message();
  EXPECT_EQ(calib->width, 64);
  EXPECT_DOUBLE_EQ(calib->distortion[0], 0.1);
  auto replay = common::OpenSequence({"tum", dir.string()});
  ASSERT_TRUE(replay.ok()) << replay.message();
  EXPECT_EQ((*replay)->size(), record.recorded());
  size_t i = 0;
  while (true) {
    auto f = (*replay)->Next();
    ASSERT_TRUE(f.ok()) << f.message();
    if (!f->has_value()) break;
    // Not recorded frames leave gaps; the ones there are lossless, with their times.
    while (i < written.size() && std::abs(written[i].timestamp_s - (*f)->timestamp_s) > 1e-6) ++i;
    ASSERT_LT(i, written.size());
    EXPECT_EQ(cv::norm((*f)->image, written[i].image, cv::NORM_INF), 0.0);
  }
  // A folder that holds a recording is not overwritten.
  auto again = RecordStage::Start(options, camera);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.message().find("holds a recording already"), std::string::npos)
      << again.message();
  fs::remove_all(dir);
}

TEST(LiveInput, StatusLineGivesRatesAndTotals) {
  LiveCounts before, now;
  before.delivered = 100;
  before.tracked = 80;
  now.delivered = 130;
  now.tracked = 95;
  now.keyframes = 4;
  now.lost = 1;
  now.merges = 2;
  now.dropped = 35;
  const std::string line = FormatStatus(now, before, 1.0);
  EXPECT_NE(line.find("30.0 fps in"), std::string::npos) << line;
  EXPECT_NE(line.find("15.0 fps tracked"), std::string::npos) << line;
  EXPECT_NE(line.find("4 keyframes"), std::string::npos) << line;
  EXPECT_NE(line.find("1 lost"), std::string::npos) << line;
  EXPECT_NE(line.find("2 merges"), std::string::npos) << line;
  EXPECT_NE(line.find("35 dropped"), std::string::npos) << line;
  EXPECT_EQ(line.find("not recorded"), std::string::npos) << line;
}

}  // namespace
}  // namespace dslam::enode
