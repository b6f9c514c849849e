// Test helper: two small maps of one scene (a textured plane seen by three keyframes each),
// as MapUpdates of node 1 before and after its merge with node 2.
#pragma once

#include <memory>

#include <opencv2/core.hpp>

#include "enode/collab/map_update.h"

namespace dslam::enode::testing {

inline common::KeyframePtr PlaneKeyframe(common::KeyframeId id, const common::Sim3d& map_from_kf) {
  auto kf = std::make_shared<common::Keyframe>();
  kf->id = id;
  kf->camera.width = 320;
  kf->camera.height = 240;
  kf->camera.fx = kf->camera.fy = 300;
  kf->camera.cx = 159.5;
  kf->camera.cy = 119.5;
  kf->map_from_kf = map_from_kf;
  kf->image = cv::Mat(240, 320, CV_8UC1);
  cv::randu(kf->image, 0, 255);
  kf->inv_depth = cv::Mat::zeros(240, 320, CV_32FC1);
  kf->variance = cv::Mat::zeros(240, 320, CV_32FC1);
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2) {
      kf->inv_depth.at<float>(y, x) = 0.5f;  // plane z = 2 in the keyframe
      kf->variance.at<float>(y, x) = 1e-4f;
    }
  return kf;
}

// Node 1's map; with `merged`, node 2's keyframes (further along x) placed in node 1's frame.
inline MapUpdate TwoMaps(bool merged) {
  MapUpdate u;
  u.node = 1;
  u.merges = 1;
  u.peer_maps = merged ? 1 : 0;
  u.reason = merged ? MapUpdate::Reason::kPeerMap : MapUpdate::Reason::kMergeCommand;
  for (uint32_t i = 0; i < 3; ++i) {
    const common::Sim3d pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.4 * i, 0, 0), 1.0);
    u.keyframes.push_back({PlaneKeyframe({1, i}, pose), pose, 1});
  }
  for (uint32_t i = 0; i + 1 < 3; ++i) {
    common::PoseGraphEdge e;
    e.from = {1, i};
    e.to = {1, i + 1};
    u.edges.push_back(e);
  }
  if (merged)
    for (uint32_t i = 0; i < 3; ++i) {
      const common::Sim3d pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.6 + 0.4 * i, 0.3, 0),
                               1.0);
      u.keyframes.push_back({PlaneKeyframe({2, i}, pose), pose, 2});
    }
  return u;
}

}  // namespace dslam::enode::testing
