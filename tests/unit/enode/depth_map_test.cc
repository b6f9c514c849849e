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

TEST(DepthMapTest, ConvergesToGroundTruthAndPropagates) {
  const common::PinholeCamera cam = testing::TexturedPlane::Camera();
  testing::TexturedPlane plane(Eigen::Vector3d(0.2, 0.1, 1.0), 2.0);
  const Rigid3d world_from_kf;
  auto kf_pyr = std::make_shared<common::ImagePyramid>(plane.Render(cam, world_from_kf), 4);
  const std::vector<float> truth = plane.InvDepth(cam, world_from_kf);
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

}  // namespace
}  // namespace dslam::enode
