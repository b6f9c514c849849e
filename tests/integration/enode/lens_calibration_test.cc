// The lens self-calibration (enode/tracking/lens_self_calibration.h) on rendered frames,
// whose calibration is exact: it must leave such a lens alone, recover a radial term planted
// in the images (dslam::testing::RadiallyDistortedSequence) to a few thousandths, and refuse
// to estimate anything from a camera that does not turn.
#include "enode/tracking/lens_self_calibration.h"

#include <gtest/gtest.h>

#include "common/camera/calibration_io.h"
#include "common/io/sequence_reader.h"
#include "support/distorted_sequence.h"
#include "support/pinhole.h"
#include "support/rendered_sequence.h"

namespace dslam::enode {
namespace {

LensSelfCalibrationResult Calibrate(const std::string& seq) {
  auto camera = common::LoadCalibration(seq + "/camera.yaml");
  EXPECT_TRUE(camera.ok()) << camera.message();
  common::SequenceOptions so;
  so.format = "tum";
  so.path = seq;
  auto reader = common::OpenSequence(so);
  EXPECT_TRUE(reader.ok()) << reader.message();
  LensSelfCalibration lens(*camera, LensSelfCalibrationOptions());
  while (!lens.Done()) {
    auto frame = (*reader)->Next();
    EXPECT_TRUE(frame.ok());
    if (!frame.ok() || !frame->has_value()) break;
    EXPECT_TRUE(lens.Add((*frame)->image).ok());
  }
  return lens.Solve();
}

// A turn at KITTI's image shape (the corners cross the wide image).
std::string WideTurn() {
  return testing::RenderedSequence("S01-D-TURN", 10.0, 30.0, /*vignetting=*/false, 1226, 370);
}

TEST(LensSelfCalibration, LeavesAnExactlyCalibratedLensAlone) {
  const LensSelfCalibrationResult r = Calibrate(WideTurn());
  ::testing::Test::RecordProperty("result", r.message);
  ASSERT_TRUE(r.estimated) << r.message;
  EXPECT_FALSE(r.applied) << r.message;
  EXPECT_LT(std::abs(r.k1), 0.003) << r.message;
  EXPECT_GT(r.rotation_deg, 15.0);
}

TEST(LensSelfCalibration, RecoversARadialTermTheCalibrationLacks) {
  for (const double k1 : {0.02, -0.015}) {
    const LensSelfCalibrationResult r = Calibrate(testing::RadiallyDistortedSequence(WideTurn(), k1));
    ::testing::Test::RecordProperty(k1 > 0 ? "result_positive" : "result_negative", r.message);
    ASSERT_TRUE(r.estimated) << r.message;
    EXPECT_TRUE(r.applied) << r.message;
    EXPECT_NEAR(r.k1, k1, 0.003) << r.message;
  }
}

TEST(LensSelfCalibration, ACameraThatDoesNotTurnIsNotCalibrated) {
  const LensSelfCalibrationResult r = Calibrate(testing::RenderedSequence("S01-A-0", 4.0, 30.0));
  EXPECT_FALSE(r.applied) << r.message;
  EXPECT_FALSE(r.message.empty());
}

TEST(LensSelfCalibration, AFrameOfAnotherSizeIsAnError) {
  LensSelfCalibration lens(testing::CentredPinhole(64, 48, 50), LensSelfCalibrationOptions());
  EXPECT_TRUE(lens.Add(cv::Mat(48, 64, CV_8UC1, cv::Scalar(128))).ok());
  EXPECT_FALSE(lens.Add(cv::Mat(40, 64, CV_8UC1, cv::Scalar(128))).ok());
  EXPECT_FALSE(lens.Add(cv::Mat(48, 64, CV_8UC3, cv::Scalar(128, 0, 0))).ok());
  EXPECT_FALSE(lens.Solve().applied);
}

TEST(LensSelfCalibration, AddsTheTermToTheCalibration) {
  common::PinholeCamera c = testing::CentredPinhole(640, 480, 500);
  c.distortion = {-0.1, 0.01, 0, 0, 0};
  const common::PinholeCamera d = WithRadialCorrection(c, 0.02);
  EXPECT_DOUBLE_EQ(d.distortion[0], -0.08);
  EXPECT_DOUBLE_EQ(d.distortion[1], 0.01);
  EXPECT_DOUBLE_EQ(d.fx, c.fx);
}

TEST(LensSelfCalibration, OptionsAreChecked) {
  LensSelfCalibrationOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.min_rotation_deg = 90.0;
  EXPECT_FALSE(o.Check().ok());
  o = LensSelfCalibrationOptions();
  o.max_abs_k1 = 0.0;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace dslam::enode
