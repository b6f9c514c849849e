// Direct alignment recovers a known SE(3) motion between two rendered views of a textured
// plane, with exact keyframe depth, coarse to fine, including a brightness change.
#include "enode/tracking/direct_tracker.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "enode/tracking/tracking_reference.h"
#include "textured_plane.h"

namespace dslam::enode {
namespace {

using common::Rigid3d;

struct Scene {
  common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane{Eigen::Vector3d(0.1, -0.2, 1.0), 2.0};
  Rigid3d world_from_kf;
  std::shared_ptr<common::ImagePyramid> kf_pyr;
  TrackingReferencePtr ref;

  Scene() {
    kf_pyr = std::make_shared<common::ImagePyramid>(plane.Render(cam, world_from_kf), 4);
    std::vector<float> d = plane.InvDepth(cam, world_from_kf);
    std::vector<float> v(d.size(), 1e-6f);
    // Semi-dense: keep pixels with gradient only.
    const common::ImageLevel& l0 = kf_pyr->level(0);
    for (size_t i = 0; i < d.size(); ++i)
      if (l0.gradient_sq[i] < 16.f) d[i] = v[i] = 0.f;
    ref = BuildTrackingReference({0, 0}, common::Sim3d(), cam, *kf_pyr, d, v);
  }
  // The plane seen from `xi` (world_from_frame = Exp(xi); the keyframe is the world).
  common::ImagePyramid Frame(const Eigen::Matrix<double, 6, 1>& xi) const {
    return common::ImagePyramid(plane.Render(cam, Rigid3d::Exp(xi)), 4);
  }
};

// Coarse to fine from pyramid level 3.
DirectTracker CoarseToFineTracker() {
  TrackerOptions opt;
  opt.coarsest_level = 3;
  return DirectTracker(opt);
}

TEST(DirectTrackerTest, RecoversKnownMotion) {
  Scene s;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.06, -0.04, 0.10, 0.02, -0.03, 0.015;
  const Rigid3d world_from_frame = Rigid3d::Exp(xi);
  cv::Mat img = s.plane.Render(s.cam, world_from_frame);
  const common::ImagePyramid frame(img, 4);
  TrackerOptions opt;
  opt.coarsest_level = 3;
  DirectTracker tracker(opt);
  const TrackResult r = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  const Rigid3d truth = world_from_frame.Inverse();  // frame_from_kf, kf = world
  ASSERT_FALSE(r.lost);
  EXPECT_GT(r.good_fraction, 0.8f);
  EXPECT_LT((r.frame_from_kf.translation - truth.translation).norm(), 0.003);
  EXPECT_LT(
      common::RotationAngle(r.frame_from_kf.rotation * truth.rotation.conjugate()) * 180 / M_PI,
      0.05);
}

TEST(DirectTrackerTest, EstimatesAffineBrightness) {
  Scene s;
  Eigen::Matrix<double, 6, 1> xi;
  xi << -0.05, 0.03, -0.05, -0.01, 0.02, 0.0;
  const Rigid3d world_from_frame = Rigid3d::Exp(xi);
  cv::Mat img = s.plane.Render(s.cam, world_from_frame);
  cv::Mat brighter;
  img.convertTo(brighter, CV_8UC1, 0.8, 20.0);  // frame = 0.8 * kf + 20
  const common::ImagePyramid frame(brighter, 4);
  TrackerOptions opt;
  opt.coarsest_level = 3;
  DirectTracker tracker(opt);
  const TrackResult r = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  const Rigid3d truth = world_from_frame.Inverse();
  ASSERT_FALSE(r.lost);
  EXPECT_LT((r.frame_from_kf.translation - truth.translation).norm(), 0.005);
  // a * I_frame + b = I_kf  =>  a = 1.25, b = -25.
  EXPECT_NEAR(r.affine_a, 1.25f, 0.03f);
  EXPECT_NEAR(r.affine_b, -25.f, 4.f);
}

// With the rotation held (enode --oracle-tracking), the alignment keeps it to the bit and
// finds the translation: the true rotation gives the true translation; a held rotation
// half a degree off stays held (a free alignment would have returned the true one).
TEST(DirectTrackerTest, HeldRotationIsKeptAndTheTranslationEstimated) {
  Scene s;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.06, -0.04, 0.10, 0.02, -0.03, 0.015;
  const common::ImagePyramid frame = s.Frame(xi);
  const Rigid3d truth = Rigid3d::Exp(xi).Inverse();
  DirectTracker tracker = CoarseToFineTracker();
  tracker.HoldRotation(truth.rotation);
  const TrackResult held = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  ASSERT_FALSE(held.lost);
  EXPECT_EQ(held.frame_from_kf.rotation.coeffs(), truth.rotation.coeffs());
  EXPECT_LT((held.frame_from_kf.translation - truth.translation).norm(), 0.003);

  const Eigen::Quaterniond off =
      truth.rotation *
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180.0, Eigen::Vector3d::UnitX()));
  tracker.HoldRotation(off);
  const TrackResult wrong = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  EXPECT_EQ(wrong.frame_from_kf.rotation.coeffs(), off.coeffs());

  tracker.HoldRotation(std::nullopt);
  const TrackResult free = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  EXPECT_LT(
      common::RotationAngle(free.frame_from_kf.rotation * truth.rotation.conjugate()) * 180 / M_PI,
      0.05);
}

TEST(DirectTrackerTest, DetectsLossOnUnrelatedImage) {
  Scene s;
  testing::TexturedPlane other(Eigen::Vector3d(0, 0, 1), 2.0, 4.0, /*seed=*/99);
  const common::ImagePyramid frame(other.Render(s.cam, Rigid3d()), 4);
  DirectTracker tracker(TrackerOptions{});
  const TrackResult r = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  EXPECT_TRUE(r.lost) << "good fraction " << r.good_fraction;
}

}  // namespace
}  // namespace dslam::enode

namespace dslam::enode {
namespace {

// A turn the constant-velocity guess did not foresee: the frame is rotated 6 degrees (and
// moved) from the guess. The first alignment from the guess fails or falls short; the
// rotation hypotheses find the true pose, judged by the photometric score.
TEST(DirectTrackerTest, FastTurnIsFoundByTheRotationHypotheses) {
  Scene s;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.02, 0.0, 0.03, 0.03, 0.10, 0.0;  // 6 deg about y (a pan), small x tilt
  const Rigid3d world_from_frame = Rigid3d::Exp(xi);
  const common::ImagePyramid frame(s.plane.Render(s.cam, world_from_frame), 4);
  const Rigid3d truth = world_from_frame.Inverse();
  TrackerOptions opt;
  opt.coarsest_level = 3;
  DirectTracker tracker(opt);
  const TrackResult r = tracker.Track(*s.ref, frame, Rigid3d(), 1.f, 0.f, {}, 0.9f);
  ASSERT_FALSE(r.lost);
  EXPECT_GT(r.attempts, 1);
  EXPECT_LT(
      common::RotationAngle(r.frame_from_kf.rotation * truth.rotation.conjugate()) * 180 / M_PI,
      0.1);
  EXPECT_LT((r.frame_from_kf.translation - truth.translation).norm(), 0.005);
  // Without the hypotheses the same start does not reach it.
  opt.ring_rotations_rad.clear();
  opt.retry_ratio = 0.f;
  const TrackResult plain = DirectTracker(opt).Track(*s.ref, frame, Rigid3d(), 1.f, 0.f);
  EXPECT_TRUE(plain.lost ||
              common::RotationAngle(plain.frame_from_kf.rotation * truth.rotation.conjugate()) *
                      180 / M_PI >
                  1.0);
}

// The level-0 snapshot keeps every stride-th valid interior pixel in scan order, the first
// included, so that at most max_points_per_level remain.
TEST(TrackingReferenceTest, KeepsEveryStrideThValidPixelInScanOrder) {
  const int w = 64, h = 48;
  common::PinholeCamera cam;
  cam.width = w;
  cam.height = h;
  cam.fx = cam.fy = 50.0;
  cam.cx = 31.5;
  cam.cy = 23.5;
  cv::Mat image(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      image.at<uint8_t>(y, x) = static_cast<uint8_t>((x * 7 + y * 13) % 251);
  const common::ImagePyramid pyramid(image, 1);
  std::vector<float> inv_depth(static_cast<size_t>(w) * h, 0.f), variance(inv_depth.size(), 0.f);
  std::vector<std::pair<int, int>> valid;  // interior pixels with depth, scan order
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if ((x * 7 + y * 3) % 5 == 0 || (x > 40 && y < 6)) {  // scattered, and one dense patch
        inv_depth[y * w + x] = 0.5f + 0.01f * x;
        variance[y * w + x] = 0.001f * (1 + y);
        if (x >= 1 && y >= 1 && x < w - 1 && y < h - 1) valid.push_back({x, y});
      }
  for (const int max_points : {0, 1, 7, 100, 10000}) {
    const TrackingReferencePtr ref = BuildTrackingReference(
        common::KeyframeId{1, 0}, common::Sim3d(), cam, pyramid, inv_depth, variance, max_points);
    const int n = static_cast<int>(valid.size());
    const int stride = max_points > 0 && n > max_points ? (n + max_points - 1) / max_points : 1;
    const ReferenceLevel& level = ref->levels[0];
    ASSERT_EQ(static_cast<int>(level.size()), (n + stride - 1) / stride) << max_points;
    if (max_points > 0) EXPECT_LE(static_cast<int>(level.size()), max_points);
    for (size_t k = 0; k < level.size(); ++k) {
      const auto [x, y] = valid[k * stride];
      ASSERT_FLOAT_EQ(level.ray_x[k], (x - level.cx) / level.fx) << max_points << " " << k;
      ASSERT_FLOAT_EQ(level.ray_y[k], (y - level.cy) / level.fy) << max_points << " " << k;
      ASSERT_EQ(level.inv_depth[k], inv_depth[y * w + x]);
      ASSERT_EQ(level.variance[k], variance[y * w + x]);
      ASSERT_EQ(level.intensity[k], static_cast<float>(image.at<uint8_t>(y, x)));
    }
  }
}

}  // namespace
}  // namespace dslam::enode
