// Relocalisation after tracking loss: features of the frame are looked up in the keyframe
// database, and for the best candidate keyframes the frame pose is estimated from 2D-3D
// correspondences (frame keypoints <-> keyframe feature points) by PnP RANSAC.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/features/feature_extraction.h"
#include "common/features/keyframe_database.h"
#include "common/geometry/rigid3.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct RelocaliserOptions {
  // Frame features (no depth needed). The descriptor type must match the database.
  common::FeatureExtractionOptions features;
  int max_candidates = 5;
  int min_database_matches = 12;
  // PnP RANSAC (cv::solvePnPRansac, deterministic).
  double reprojection_error_px = 3.0;
  int pnp_iterations = 300;
  double pnp_confidence = 0.999;
  int min_inliers = 25;

  common::Status Check() const;
};

struct Relocalisation {
  common::KeyframeId keyframe;  // the keyframe the frame was localised against
  // Frame pose relative to that keyframe, in the keyframe's depth units (what tracking
  // against the keyframe uses).
  common::Rigid3d frame_from_kf;
  common::Sim3d map_from_frame;  // = map_from_kf * kf_from_frame
  int inliers = 0;
  int candidates_tried = 0;
};

// `keyframes` gives the keyframes (features, current poses) the database ids refer to;
// database hits absent from it are ignored.
common::Result<Relocalisation> Relocalise(const cv::Mat& image,
                                          const common::PinholeCamera& camera,
                                          const common::KeyframeDatabase& database,
                                          const std::vector<common::KeyframePtr>& keyframes,
                                          const RelocaliserOptions& options);

}  // namespace dslam::enode
