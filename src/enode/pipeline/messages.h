// Payloads passed between the enode's pipeline threads (each carries its timestamp).
#pragma once

#include <memory>
#include <optional>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/vignette.h"
#include "common/geometry/rigid3.h"
#include "common/image/image_pyramid.h"
#include "common/map/map_types.h"
#include "enode/tracking/tracking_reference.h"
#include "enode/tracking/two_view_initializer.h"

namespace dslam::enode {

// An undistorted camera frame with its pyramid (built once by the input thread).
struct FramePacket {
  int index = 0;
  double timestamp_s = 0.0;
  cv::Mat image;  // CV_8UC1, undistorted
  std::shared_ptr<const common::ImagePyramid> pyramid;
};
using FramePtr = std::shared_ptr<const FramePacket>;

// tracking -> mapping: start the map from a two-view geometry.
struct InitRequest {
  FramePtr keyframe;
  FramePtr second;
  common::Rigid3d second_from_kf;  // unit baseline
  std::vector<DepthSeed> seeds;    // inverse depths in baseline units
  // After a tracking loss: the map so far is finished and this starts the next sub-map
  // (its own map id and frame).
  bool new_submap = false;
};

// tracking -> mapping: a tracked frame (refines the keyframe depth; may start a keyframe).
struct TrackedFrame {
  FramePtr frame;
  common::KeyframeId kf;
  common::Rigid3d frame_from_kf;
  float affine_a = 1.f, affine_b = 0.f;  // of intensities divided by `vignette`
  bool make_keyframe = false;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
  // The camera's vignetting as tracking knew it (null: none): depth filter and window use it.
  std::shared_ptr<const common::Vignette> vignette;
};

// tracking -> mapping: after a loss, the frame was relocalised against an earlier keyframe
// of the map; mapping verifies the pose by direct alignment and, if it holds, starts a new
// keyframe at the frame from that keyframe's depth.
struct RelocaliseRequest {
  FramePtr frame;
  common::KeyframePtr keyframe;
  common::Rigid3d frame_from_kf;  // the relocaliser's estimate, in the keyframe's units
};

using MappingRequest = std::variant<InitRequest, TrackedFrame, RelocaliseRequest>;

// mapping -> tracking: the keyframe to track against (always the latest state).
struct MappingUpdate {
  TrackingReferencePtr reference;
  // Set for the answer to an InitRequest: second_from_kf in keyframe units.
  std::optional<common::Rigid3d> second_from_kf;
  // Set for the answer to a RelocaliseRequest: whether the relocalisation was accepted (then
  // `reference` is the new keyframe at the relocalised frame, which has frame_from_kf = I).
  std::optional<bool> relocalised;
  // Finished keyframes mapping had handed on to constraint search when it answered (the
  // newest finished ones wait in the local window first, MappingOptions::window_pending).
  int keyframes_handed_on = 0;
};

// mapping -> constraint search -> optimisation: a finished keyframe and the odometry edge
// from its predecessor (none for the first keyframe).
struct FinishedKeyframe {
  std::shared_ptr<common::Keyframe> keyframe;
  std::optional<common::PoseGraphEdge> edge_from_previous;
  std::vector<common::PoseGraphEdge> extra_edges;  // loop / neighbour constraints
  // Earlier keyframes of the same chain that the local window related this one with: those
  // it optimised this one with (its anchors) and those it optimised them with. Their
  // relative poses are already measured, on the same images.
  std::vector<common::KeyframeId> window_related;
};

// collaboration -> optimisation: the merged peers' part of the joined pose graph, in this
// node's map frame (JoinedMap::PeerPart): the peers' keyframes at their current poses, the
// peers' own edges and the edges between their keyframes and ours. The latest one replaces
// the one before; the optimisation thread solves the joined graph with the own keyframes
// held fixed (the own map is authoritative).
struct PeerGraph {
  std::shared_ptr<const common::PoseGraph> graph;
};

// What the optimisation thread takes, in order, from one queue: the node's finished
// keyframes (constraint search), loop closures the mnode found between two own keyframes,
// and the peers' part of the joined graph (both from the collaboration thread).
using OptimisationInput = std::variant<FinishedKeyframe, common::LoopClosureCommand, PeerGraph>;

}  // namespace dslam::enode
