// Test helper: a keyframe made from a rendered frame with exact depth (ground truth), at
// pixels with useful gradient, with features, posed in the world frame (metric).
#pragma once

#include <memory>

#include <opencv2/imgproc.hpp>

#include "common/features/feature_extraction.h"
#include "common/map/map_types.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::testing {

inline common::Keyframe RenderedKeyframe(tools::Rasteriser& rasteriser,
                                         const common::PinholeCamera& camera,
                                         const common::Rigid3d& world_from_cam,
                                         common::KeyframeId id,
                                         const common::FeatureExtractionOptions& features = {}) {
  const tools::RenderedFrame frame = rasteriser.Render(world_from_cam);
  common::Keyframe kf;
  kf.id = id;
  kf.camera = camera;
  kf.map_from_kf = common::Sim3d(world_from_cam);
  frame.intensity.convertTo(kf.image, CV_8U, 255.0);
  cv::Mat gx, gy, mag;
  cv::Sobel(kf.image, gx, CV_32F, 1, 0);
  cv::Sobel(kf.image, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  kf.inv_depth = cv::Mat::zeros(kf.image.size(), CV_32FC1);
  kf.variance = cv::Mat::zeros(kf.image.size(), CV_32FC1);
  for (int y = 0; y < kf.image.rows; ++y)
    for (int x = 0; x < kf.image.cols; ++x) {
      const float z = frame.depth_m.at<float>(y, x);
      if (z > 0 && mag.at<float>(y, x) > 20.f) {
        kf.inv_depth.at<float>(y, x) = 1.f / z;
        kf.variance.at<float>(y, x) = 1e-6f;
      }
    }
  CHECK(common::ExtractKeyframeFeatures(features, &kf).ok());
  return kf;
}

}  // namespace dslam::testing
