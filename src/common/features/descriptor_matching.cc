#include "common/features/descriptor_matching.h"

#include <opencv2/features2d.hpp>

namespace dslam::common {

Status MatchOptions::Check() const {
  if (!(ratio > 0.0 && ratio <= 1.0)) return Status::Error("matching: ratio must be in (0, 1]");
  return Status::Ok();
}

int NormForDescriptorType(DescriptorType type) {
  return type == DescriptorType::kOrb ? cv::NORM_HAMMING : cv::NORM_L2;
}

Result<std::vector<FeatureMatch>> MatchDescriptors(const cv::Mat& query, const cv::Mat& train,
                                                   DescriptorType type,
                                                   const MatchOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  if (type == DescriptorType::kNone) return Status::Error("matching: no descriptor type");
  std::vector<FeatureMatch> out;
  if (query.empty() || train.empty()) return out;
  if (query.type() != train.type() || query.cols != train.cols)
    return Status::Error("matching: descriptor sets differ in type or length");
  const int expected = type == DescriptorType::kOrb ? CV_8U : CV_32F;
  if (query.depth() != expected) return Status::Error("matching: descriptor depth mismatch");

  cv::BFMatcher matcher(NormForDescriptorType(type), /*crossCheck=*/false);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query, train, knn, 2);
  std::vector<int> best_query_for_train;
  if (options.mutual) {
    std::vector<cv::DMatch> back;
    matcher.match(train, query, back);
    best_query_for_train.assign(train.rows, -1);
    for (const cv::DMatch& m : back) best_query_for_train[m.queryIdx] = m.trainIdx;
  }
  for (const std::vector<cv::DMatch>& k : knn) {
    if (k.empty()) continue;
    const cv::DMatch& best = k[0];
    if (k.size() > 1 && !(best.distance < options.ratio * k[1].distance)) continue;
    if (options.max_distance > 0.0 && best.distance > options.max_distance) continue;
    if (options.mutual && best_query_for_train[best.trainIdx] != best.queryIdx) continue;
    out.push_back({best.queryIdx, best.trainIdx, best.distance});
  }
  return out;
}

}  // namespace dslam::common
