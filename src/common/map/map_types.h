// The data model shared by both daemons (DESIGN.md, "Data model"). Plain structs: protobuf
// types appear only in common/wire, which converts to and from these.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/sim3.h"
#include "common/map/keyframe_id.h"

namespace dslam::common {

enum class DescriptorType : uint8_t { kNone = 0, kSift = 1, kOrb = 2 };

// A feature of a keyframe, at a pixel with confident depth (V(x) < T * D(x)).
struct Feature {
  Eigen::Vector2f px = Eigen::Vector2f::Zero();          // pixel in the keyframe image
  Eigen::Vector3f point_in_kf = Eigen::Vector3f::Zero();  // 3D point, keyframe coordinates
  float size = 0.f, angle = 0.f, response = 0.f;
  int octave = 0;
  // Standard deviation of the point's depth z, when the keyframe travelled without its
  // depth maps (the mnode's form); 0: read it from the keyframe's variance
  // (common::FeatureDepthSigma).
  float depth_sigma = 0.f;
};

struct Keyframe {
  KeyframeId id;
  double timestamp_s = 0.0;
  // Pose of the keyframe in its node's map (camera-to-map); map scale is arbitrary.
  Sim3d map_from_kf;
  PinholeCamera camera;  // undistorted pinhole camera of `image`
  cv::Mat image;         // CV_8UC1
  // Semi-dense inverse depth and its variance, CV_32FC1, same size as image. Pixels
  // without depth hold 0 in both.
  cv::Mat inv_depth;
  cv::Mat variance;
  std::vector<Feature> features;
  DescriptorType descriptor_type = DescriptorType::kNone;
  cv::Mat descriptors;  // one row per feature: CV_32F (SIFT, 128) or CV_8U (ORB, 32)
};
using KeyframePtr = std::shared_ptr<const Keyframe>;

struct PoseGraphVertex {
  KeyframeId id;
  Sim3d map_from_kf;
};

struct PoseGraphEdge {
  KeyframeId from;  // i
  KeyframeId to;    // j
  Sim3d from_from_to;  // measured kf_i_from_kf_j
  Matrix7d information = Matrix7d::Identity();  // over (v, w, sigma) of Sim3d::Log
};

struct PoseGraph {
  uint32_t node = 0;
  uint64_t revision = 0;  // increases with every optimisation
  std::vector<PoseGraphVertex> vertices;
  std::vector<PoseGraphEdge> edges;
};

struct VirtualObject {
  uint64_t id = 0;  // globally unique: owner node in the high 32 bits
  uint32_t owner = 0;
  KeyframeId anchor;
  Sim3d anchor_from_object;  // pose relative to the anchor keyframe
  double size = 0.05;        // edge length, in the anchor keyframe's units
  uint32_t rgba = 0x3080ffffu;
  bool removed = false;
};

struct LoopClosureCommand {
  KeyframeId a;
  KeyframeId b;
  Sim3d a_from_b;
  int inliers = 0;
};

struct KeyframeCorrespondence {
  KeyframeId own;
  KeyframeId peer;
  Sim3d own_from_peer;  // relative pose between the two keyframes
  int inliers = 0;
};

// The information of a pose-graph edge measured from matched features between two
// keyframes (the mnode's loop closures and merge correspondences): more inliers, more
// confident, within [10, 200] on every axis.
inline Matrix7d FeatureEdgeInformation(int inliers) {
  const double w = inliers < 10 ? 10.0 : inliers > 200 ? 200.0 : static_cast<double>(inliers);
  return Matrix7d::Identity() * w;
}

struct MergeCommand {
  uint32_t peer_node = 0;
  std::string peer_address;  // host:port of the peer's map-merge listener
  Sim3d own_map_from_peer_map;
  std::vector<KeyframeCorrespondence> correspondences;
  bool send_map = false;  // true: this node sends its map to the peer (the lighter one)
};

struct MapTransfer {
  uint32_t node = 0;
  std::vector<Keyframe> keyframes;
  PoseGraph pose_graph;
  std::vector<VirtualObject> objects;
};

}  // namespace dslam::common
