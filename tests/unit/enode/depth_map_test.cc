// The depth filter converges to the ground-truth inverse depth of a textured plane from
// frames with known poses, starting without any depth; propagation keeps it.
#include <gtest/gtest.h>

#include <algorithm>

#include "enode/mapping/depth_map.h"
#include "textured_plane.h"

namespace dslam::enode {
namespace {

using common::Rigid3d;

double MedianRelativeError(const DepthMap& map, const std::vector<float>& truth, int* count) {
  std::vector<double> errs;
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x) {
      const DepthPixel& p = map.at(x, y);
      if (!p.valid) continue;
      const float t = truth[static_cast<size_t>(y) * map.width() + x];
      errs.push_back(std::abs(p.inv_depth - t) / t);
    }
  *count = static_cast<int>(errs.size());
  if (errs.empty()) return 1e9;
  std::nth_element(errs.begin(), errs.begin() + errs.size() / 2, errs.end());
  return errs[errs.size() / 2];
}

// A textured plane seen by a keyframe at the origin: its pyramid and true inverse depth.
struct PlaneKeyframe {
  common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane{Eigen::Vector3d(0.2, 0.1, 1.0), 2.0};
  std::shared_ptr<common::ImagePyramid> pyramid =
      std::make_shared<common::ImagePyramid>(plane.Render(cam, Rigid3d()), 4);
  std::vector<float> truth = plane.InvDepth(cam, Rigid3d());
};

TEST(DepthMapTest, ConvergesToGroundTruthAndPropagates) {
  const PlaneKeyframe scene;
  const common::PinholeCamera& cam = scene.cam;
  const testing::TexturedPlane& plane = scene.plane;
  const auto& kf_pyr = scene.pyramid;
  const std::vector<float>& truth = scene.truth;
  DepthMapOptions opt;
  DepthMap map(cam, kf_pyr, opt);
  ASSERT_EQ(map.NumValid(), 0);
  // Sideways then forward motion, a few centimetres per frame.
  for (int i = 1; i <= 8; ++i) {
    const Rigid3d world_from_frame(Eigen::Quaterniond(Eigen::AngleAxisd(0.004 * i, Eigen::Vector3d::UnitY())),
                                   Eigen::Vector3d(0.03 * i, 0.01 * i, 0.02 * i));
    const common::ImagePyramid frame(plane.Render(cam, world_from_frame), 4);
    map.Observe(frame, world_from_frame.Inverse(), 1.f, 0.f, /*create=*/true);
    map.Regularise();
  }
  int count = 0;
  const double err = MedianRelativeError(map, truth, &count);
  EXPECT_GT(count, cam.width * cam.height / 10) << "semi-dense coverage";
  EXPECT_LT(err, 0.01) << "median relative inverse depth error";

  // Propagation into a new keyframe keeps the depth.
  const Rigid3d world_from_new(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0.0, 0.1));
  auto new_pyr = std::make_shared<common::ImagePyramid>(plane.Render(cam, world_from_new), 4);
  std::unique_ptr<DepthMap> moved = map.Propagate(world_from_new.Inverse(), new_pyr);
  int moved_count = 0;
  const double moved_err = MedianRelativeError(*moved, plane.InvDepth(cam, world_from_new), &moved_count);
  EXPECT_GT(moved_count, count / 2);
  EXPECT_LT(moved_err, 0.015);
}

// Long-consistent pixels take turns (converged_stride 2): after the filter has converged
// they are searched in every other frame, and the depth is as accurate as when every pixel
// is searched in every frame.
TEST(DepthMapTest, ConvergedPixelsTakeTurnsWithoutLosingAccuracy) {
  const PlaneKeyframe scene;
  const common::PinholeCamera& cam = scene.cam;
  const testing::TexturedPlane& plane = scene.plane;
  const auto& kf_pyr = scene.pyramid;
  const std::vector<float>& truth = scene.truth;
  double err[2];
  int last_searched[2];
  for (int s = 0; s < 2; ++s) {
    DepthMapOptions opt;
    opt.converged_stride = s + 1;
    DepthMap map(cam, kf_pyr, opt);
    for (int i = 1; i <= 30; ++i) {
      const Rigid3d world_from_frame(
          Eigen::Quaterniond(Eigen::AngleAxisd(0.002 * i, Eigen::Vector3d::UnitY())),
          Eigen::Vector3d(0.01 * i, 0.004 * i, 0.005 * i));
      const common::ImagePyramid frame(plane.Render(cam, world_from_frame), 4);
      const ObserveStats st = map.Observe(frame, world_from_frame.Inverse(), 1.f, 0.f, true);
      last_searched[s] = st.updated + st.failed;
      map.Regularise();
    }
    int count = 0;
    err[s] = MedianRelativeError(map, truth, &count);
    EXPECT_GT(count, cam.width * cam.height / 10) << "stride " << s + 1;
  }
  EXPECT_LT(last_searched[1], 0.6 * last_searched[0])
      << "searched pixels in the last frame: " << last_searched[1] << " against " << last_searched[0];
  EXPECT_LT(err[1], 0.01) << "median relative inverse depth error, stride 2";
  EXPECT_LT(err[1], 1.3 * err[0] + 1e-4) << "stride 2 " << err[1] << " against " << err[0];
}

}  // namespace
}  // namespace dslam::enode
