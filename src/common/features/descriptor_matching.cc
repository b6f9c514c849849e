#include "common/features/descriptor_matching.h"

#include <cfloat>

#include <opencv2/features2d.hpp>

namespace dslam::common {
namespace {

Status CheckDescriptors(const cv::Mat& query, const cv::Mat& train, DescriptorType type,
                        const MatchOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  if (type == DescriptorType::kNone) return Status::Error("matching: no descriptor type");
  if (query.empty() || train.empty()) return Status::Ok();
  if (query.type() != train.type() || query.cols != train.cols)
    return Status::Error("matching: descriptor sets differ in type or length");
  const int expected = type == DescriptorType::kOrb ? CV_8U : CV_32F;
  if (query.depth() != expected) return Status::Error("matching: descriptor depth mismatch");
  return Status::Ok();
}

// Ratio test (and mutual check) of every row of a rows x cols distance matrix read through
// `dist(row, col)`, with cv::BFMatcher's choices: candidates scanned in index order, a
// candidate replaces the best only when strictly closer (ties keep the lower index), and
// distances of FLT_MAX or more never match.
template <typename Dist>
std::vector<FeatureMatch> SelectMatches(int rows, int cols, const Dist& dist,
                                        const MatchOptions& options) {
  std::vector<int> best_row_for_col;
  if (options.mutual) {
    best_row_for_col.assign(cols, -1);
    std::vector<float> best(cols, FLT_MAX);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const float d = dist(r, c);
        if (d < best[c]) {
          best[c] = d;
          best_row_for_col[c] = r;
        }
      }
  }
  std::vector<FeatureMatch> out;
  for (int r = 0; r < rows; ++r) {
    float d1 = FLT_MAX, d2 = FLT_MAX;
    int c1 = -1, c2 = -1;
    for (int c = 0; c < cols; ++c) {
      const float d = dist(r, c);
      if (!(d < d2)) continue;
      if (d < d1) {
        d2 = d1;
        c2 = c1;
        d1 = d;
        c1 = c;
      } else {
        d2 = d;
        c2 = c;
      }
    }
    if (c1 < 0) continue;
    if (c2 >= 0 && !(d1 < options.ratio * d2)) continue;
    if (options.max_distance > 0.0 && d1 > options.max_distance) continue;
    if (options.mutual && best_row_for_col[c1] != r) continue;
    out.push_back({r, c1, d1});
  }
  return out;
}

}  // namespace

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
  DSLAM_RETURN_IF_ERROR(CheckDescriptors(query, train, type, options));
  std::vector<FeatureMatch> out;
  if (query.empty() || train.empty()) return out;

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

Result<BidirectionalMatches> MatchDescriptorsBothWays(const cv::Mat& query, const cv::Mat& train,
                                                      DescriptorType type,
                                                      const MatchOptions& options) {
  DSLAM_RETURN_IF_ERROR(CheckDescriptors(query, train, type, options));
  BidirectionalMatches out;
  if (query.empty() || train.empty()) return out;
  // The distances cv::BFMatcher compares (the same OpenCV kernel, so the same bits), once.
  const int norm = NormForDescriptorType(type);
  const int dtype = norm == cv::NORM_HAMMING ? CV_32S : CV_32F;
  cv::Mat dist;
  cv::batchDistance(query, train, dist, dtype, cv::noArray(), norm, /*K=*/0);
  if (dtype != CV_32F) dist.convertTo(dist, CV_32F);
  const int nq = query.rows, nt = train.rows;
  const float* d = dist.ptr<float>();
  const size_t step = dist.step1();
  out.query_to_train = SelectMatches(
      nq, nt, [&](int r, int c) { return d[r * step + c]; }, options);
  cv::Mat dist_t = dist.t();
  const float* dt = dist_t.ptr<float>();
  const size_t step_t = dist_t.step1();
  out.train_to_query = SelectMatches(
      nt, nq, [&](int r, int c) { return dt[r * step_t + c]; }, options);
  return out;
}

}  // namespace dslam::common
