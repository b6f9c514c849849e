// Keypoint features of a keyframe at pixels with confident semi-dense depth
// (DESIGN.md "Data model": V(x) < T * D(x)), with their 3D points in keyframe coordinates.
// Shared by the enode (constraint search, relocalisation) and the mnode (overlap detection).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::common {

struct FeatureExtractionOptions {
  DescriptorType type = DescriptorType::kSift;
  // Features kept per image, strongest response first. 200-300 keeps the mnode's
  // database queries fast (docs/backend.md).
  int max_features = 250;
  // Keypoints detected before the depth filter (the filter typically removes half).
  int max_detections = 1000;
  // Confidence: a depth pixel x counts when D(x) > 0 and V(x) < confidence_t * D(x).
  double confidence_t = 0.01;
  // A keypoint takes the depth of the nearest confident pixel within this radius.
  int search_radius_px = 2;
  // Keypoints closer than this to the image border are dropped.
  int border_px = 8;
  // Detection and description run on the image halved until it is at most this wide
  // (0: the full image); keypoints are reported in full-image pixels. SIFT doubles its
  // input first, so a 1226-pixel-wide frame costs a 2452-pixel pyramid.
  int max_width = 0;
  // SIFT detector thresholds (OpenCV defaults).
  double sift_contrast_threshold = 0.04;
  double sift_edge_threshold = 10.0;
  // ORB pyramid.
  int orb_levels = 8;
  float orb_scale_factor = 1.2f;

  Status Check() const;
};

struct ExtractedFeatures {
  std::vector<Feature> features;
  DescriptorType type = DescriptorType::kNone;
  cv::Mat descriptors;  // one row per feature (CV_32F x 128 SIFT, CV_8U x 32 ORB)
};

// Detects keypoints on `image` (CV_8UC1) and keeps those whose nearest confident
// semi-dense pixel lies within options.search_radius_px; its inverse depth d gives the
// 3D point p = (1 / d) * K^-1 [u v 1] at the keypoint (u, v).
Result<ExtractedFeatures> ExtractFeatures(const cv::Mat& image, const cv::Mat& inv_depth,
                                          const cv::Mat& variance, const PinholeCamera& camera,
                                          const FeatureExtractionOptions& options);

// Runs ExtractFeatures on the keyframe's image and depth and fills its features,
// descriptors and descriptor_type.
Status ExtractKeyframeFeatures(const FeatureExtractionOptions& options, Keyframe* keyframe);

// Keypoints and descriptors of an image without depth (a tracking frame, for relocalisation):
// `features[i].point_in_kf` is zero. A non-empty `mask` (CV_8UC1, image size) drops the
// keypoints at its zero pixels from the strongest options.max_detections before they are
// described (ignored when options.max_width halves the image).
Result<ExtractedFeatures> DetectAndDescribe(const cv::Mat& image,
                                            const FeatureExtractionOptions& options,
                                            const cv::Mat& mask = cv::Mat());

}  // namespace dslam::common
