// PacedSource: a recorded sequence played like a camera. Frames come in order from the
// producer thread; a slow consumer loses the oldest ones (counted), never slows the source;
// the source ends, fails or vanishes like a camera. No timed assertions: counts only.
#include "common/io/paced_source.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

namespace dslam::common {
namespace {

// `n` tiny frames at `fps` (timestamps from 100 s); frame `fail_at` cannot be read.
class FakeSequence : public SequenceReader {
 public:
  FakeSequence(int n, double fps, int fail_at = -1) : n_(n), fps_(fps), fail_at_(fail_at) {}
  Result<std::optional<Frame>> Next() override {
    if (next_ == fail_at_) return Status::Error("cannot read image " + std::to_string(next_));
    if (next_ >= n_) return std::optional<Frame>();
    Frame f;
    f.index = next_;
    f.timestamp_s = 100.0 + next_ / fps_;
    f.image = cv::Mat(4, 6, CV_8UC1, cv::Scalar(next_ % 256));
    ++next_;
    return std::optional<Frame>(std::move(f));
  }
  int size() const override { return n_; }
  cv::Size image_size() const override { return {6, 4}; }

 private:
  int n_;
  double fps_;
  int fail_at_;
  int next_ = 0;
};

// Every frame Next() gives until the end (or an error, returned in `status`).
std::vector<Frame> Drain(PacedSource* source, Status* status,
                         std::chrono::milliseconds per_frame = std::chrono::milliseconds(0)) {
  std::vector<Frame> frames;
  while (true) {
    auto next = source->Next();
    if (!next.ok()) {
      *status = next.status();
      break;
    }
    if (!next->has_value()) break;
    frames.push_back(std::move(**next));
    if (per_frame.count() > 0) std::this_thread::sleep_for(per_frame);
  }
  return frames;
}

TEST(PacedSource, DeliversInOrderUntilTheEnd) {
  PacedSource source(std::make_unique<FakeSequence>(30, 300.0), PacedSourceOptions{});
  EXPECT_EQ(source.size(), -1);
  EXPECT_EQ(source.image_size(), cv::Size(6, 4));
  Status status;
  const std::vector<Frame> frames = Drain(&source, &status);
  EXPECT_TRUE(status.ok()) << status.message();
  // However the threads were scheduled, every frame is either delivered or counted missed.
  EXPECT_EQ(static_cast<int>(frames.size()) + source.missed(), 30);
  for (size_t i = 1; i < frames.size(); ++i) {
    EXPECT_GT(frames[i].index, frames[i - 1].index);
    EXPECT_GT(frames[i].timestamp_s, frames[i - 1].timestamp_s);  // the recorded times
  }
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().index, 29);  // the newest frame is never the one lost
  auto after = source.Next();          // the end stays the end
  ASSERT_TRUE(after.ok());
  EXPECT_FALSE(after->has_value());
}

TEST(PacedSource, ASlowConsumerLosesTheOldestFramesNotTheSourceItsPace) {
  PacedSourceOptions options;
  options.fps = 400;  // 2.5 ms per frame, the consumer takes 20 ms
  options.buffers = 2;
  PacedSource source(std::make_unique<FakeSequence>(60, 30.0), options);
  Status status;
  const std::vector<Frame> frames = Drain(&source, &status, std::chrono::milliseconds(20));
  EXPECT_TRUE(status.ok()) << status.message();
  EXPECT_GT(source.missed(), 0);
  EXPECT_LT(static_cast<int>(frames.size()), 60);
  EXPECT_EQ(static_cast<int>(frames.size()) + source.missed(), 60);
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().index, 59);
}

TEST(PacedSource, VanishesAfterNFramesLikeAnUnpluggedCamera) {
  PacedSourceOptions options;
  options.fps = 1000;
  options.buffers = 100;  // nothing lost: exactly N delivered
  options.vanish_after = 7;
  PacedSource source(std::make_unique<FakeSequence>(50, 30.0), options);
  Status status;
  const std::vector<Frame> frames = Drain(&source, &status);
  EXPECT_EQ(frames.size(), 7u);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("vanished after 7 frames"), std::string::npos)
      << status.message();
}

TEST(PacedSource, AReadErrorOfTheRecordingComesAfterTheFramesBeforeIt) {
  PacedSourceOptions options;
  options.fps = 1000;
  options.buffers = 100;
  PacedSource source(std::make_unique<FakeSequence>(50, 30.0, /*fail_at=*/5), options);
  Status status;
  const std::vector<Frame> frames = Drain(&source, &status);
  EXPECT_EQ(frames.size(), 5u);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("cannot read image 5"), std::string::npos) << status.message();
}

TEST(PacedSource, DestroyedWhileWaitingForAFarFrameEndsAtOnce) {
  // Frames 10 s apart: the destructor must cut the producer's wait short (else this hangs).
  auto source =
      std::make_unique<PacedSource>(std::make_unique<FakeSequence>(5, 0.1), PacedSourceOptions{});
  auto first = source->Next();
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE(first->has_value());
  source.reset();
}

TEST(PacedSource, OptionsAreChecked) {
  PacedSourceOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.fps = -1;
  EXPECT_FALSE(o.Check().ok());
  o = PacedSourceOptions();
  o.buffers = 0;
  EXPECT_FALSE(o.Check().ok());
  o = PacedSourceOptions();
  o.vanish_after = -2;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace dslam::common
