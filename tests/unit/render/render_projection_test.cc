// A textured point seen in two rendered frames lands where the ground-truth poses and the
// rendered depth predict: back-project strong-gradient pixels of frame A with A's depth,
// project them into frame B, compare depths and local patches (NCC).
#include <algorithm>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::tools {
namespace {

const Scene& SharedScene() {
  static const Scene scene = BuildScene(SceneOptions()).value();
  return scene;
}

double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar mean_a, std_a, mean_b, std_b;
  cv::meanStdDev(a, mean_a, std_a);
  cv::meanStdDev(b, mean_b, std_b);
  if (std_a[0] < 1e-6 || std_b[0] < 1e-6) return 0.0;
  cv::Mat a0 = a - mean_a[0], b0 = b - mean_b[0];
  return a0.dot(b0) / (a.total() * std_a[0] * std_b[0]);
}

struct Transfer {
  int candidates = 0;
  int inside = 0;
  int depth_consistent = 0;
  std::vector<double> ncc;
};

// Transfers strong-gradient pixels of frame A into frame B with world_from_b.
Transfer TransferPixels(const common::PinholeCamera& camera, const RenderedFrame& a,
                        const common::Rigid3d& world_from_a, const RenderedFrame& b,
                        const common::Rigid3d& world_from_b) {
  cv::Mat gx, gy, magnitude;
  cv::Sobel(a.intensity, gx, CV_32F, 1, 0);
  cv::Sobel(a.intensity, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  const common::Rigid3d b_from_a = world_from_b.Inverse() * world_from_a;
  constexpr int kHalf = 4;
  Transfer out;
  for (int y = 12; y < camera.height - 12; y += 6) {
    for (int x = 12; x < camera.width - 12; x += 6) {
      if (magnitude.at<float>(y, x) < 0.4f) continue;
      const float z = a.depth_m.at<float>(y, x);
      double z_min, z_max;
      cv::minMaxLoc(a.depth_m(cv::Rect(x - kHalf, y - kHalf, 2 * kHalf + 1, 2 * kHalf + 1)),
                    &z_min, &z_max);
      if (z <= 0.f || z_max > 1.02 * z_min) continue;  // skip depth edges
      ++out.candidates;
      const Eigen::Vector3d in_b = b_from_a * (z * camera.Unproject(Eigen::Vector2d(x, y)));
      const Eigen::Vector2d px = camera.Project(in_b);
      if (px.x() < 12 || px.y() < 12 || px.x() > camera.width - 13 ||
          px.y() > camera.height - 13) {
        continue;
      }
      ++out.inside;
      const float z_b = b.depth_m.at<float>(static_cast<int>(std::lround(px.y())),
                                            static_cast<int>(std::lround(px.x())));
      if (std::abs(z_b - in_b.z()) > 0.01 * in_b.z()) continue;  // occluded in B
      ++out.depth_consistent;
      cv::Mat patch_a = a.intensity(cv::Rect(x - kHalf, y - kHalf, 2 * kHalf + 1, 2 * kHalf + 1));
      cv::Mat patch_b;
      cv::getRectSubPix(b.intensity, cv::Size(2 * kHalf + 1, 2 * kHalf + 1),
                        cv::Point2f(static_cast<float>(px.x()), static_cast<float>(px.y())),
                        patch_b);
      out.ncc.push_back(Ncc(patch_a, patch_b));
    }
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double FractionAbove(const std::vector<double>& v, double threshold) {
  if (v.empty()) return 0.0;
  return static_cast<double>(std::count_if(v.begin(), v.end(),
                                           [&](double x) { return x > threshold; })) /
         v.size();
}

class RenderProjectionTest : public ::testing::TestWithParam<const char*> {};

TEST_P(RenderProjectionTest, PixelsTransferWithGroundTruthPosesAndDepth) {
  const SequenceSpec sequence = FindSequence(GetParam()).value();
  const common::PinholeCamera camera = DefaultCamera(640, 480);
  Rasteriser rasteriser(&SharedScene(), camera);
  const common::Rigid3d world_from_a = WorldFromCam(sequence, 1.0);
  const common::Rigid3d world_from_b = WorldFromCam(sequence, 1.6);
  const RenderedFrame a = rasteriser.Render(world_from_a);
  const RenderedFrame b = rasteriser.Render(world_from_b);
  // The frames really differ by several pixels of motion.
  ASSERT_GT((world_from_a.translation - world_from_b.translation).norm(), 0.02);

  const Transfer good = TransferPixels(camera, a, world_from_a, b, world_from_b);
  ASSERT_GT(good.candidates, 300);
  ASSERT_GT(good.inside, 200);
  EXPECT_GT(static_cast<double>(good.depth_consistent) / good.inside, 0.9);
  EXPECT_GT(Median(good.ncc), 0.95);
  EXPECT_GT(FractionAbove(good.ncc, 0.9), 0.85);

  // Negative control: a pose wrong by 1 cm sideways breaks the transfer.
  common::Rigid3d wrong = world_from_b;
  wrong.translation += wrong.rotation * Eigen::Vector3d(0.01, 0.0, 0.0);
  const Transfer bad = TransferPixels(camera, a, world_from_a, b, wrong);
  ASSERT_GT(bad.ncc.size(), 100u);
  EXPECT_LT(FractionAbove(bad.ncc, 0.9), 0.5);
}

INSTANTIATE_TEST_SUITE_P(AllPaths, RenderProjectionTest,
                         ::testing::Values("S01-A-0", "S01-B-N20", "S01-C-0"));

TEST(RenderDepthTest, TablePixelsHaveTheTablePlaneDepth) {
  const common::PinholeCamera camera = DefaultCamera(320, 240);
  Rasteriser rasteriser(&SharedScene(), camera);
  const common::Rigid3d world_from_cam = WorldFromCam(FindSequence("S01-A-0").value(), 3.0);
  const RenderedFrame frame = rasteriser.Render(world_from_cam);
  const Eigen::Matrix3d r = world_from_cam.rotation.toRotationMatrix();
  int on_plane = 0, in_front = 0, behind = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      // Depth of the table-top plane z = 0 along this pixel's ray.
      const Eigen::Vector3d ray = r * camera.Unproject(Eigen::Vector2d(x, y));
      const double plane_z = -world_from_cam.translation.z() / ray.z();
      const double z = frame.depth_m.at<float>(y, x);
      if (std::abs(z - plane_z) < 1e-3 * plane_z) {
        ++on_plane;
      } else if (z < plane_z) {
        ++in_front;  // a box
      } else {
        ++behind;  // floor beyond the table edge
      }
    }
  }
  const int total = camera.width * camera.height;
  EXPECT_GT(on_plane, total / 3);
  EXPECT_GT(in_front, total / 50);
  EXPECT_LT(behind, total / 4);
}

}  // namespace
}  // namespace dslam::tools
