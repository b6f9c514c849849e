#include "common/eval/trajectory_plot.h"

#include <algorithm>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::common {

Status PlotTrajectories(const std::vector<PosePair>& unsorted, const std::string& title,
                        const std::string& png_path, int size_px) {
  if (unsorted.size() < 2) return Status::Error("plot: needs at least 2 poses");
  std::vector<PosePair> pairs = unsorted;
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const PosePair& a, const PosePair& b) { return a.timestamp_s < b.timestamp_s; });
  // Principal plane of the ground truth.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) mean += p.gt.translation;
  mean /= static_cast<double>(pairs.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pairs) {
    const Eigen::Vector3d d = p.gt.translation - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d ax = eig.eigenvectors().col(2), ay = eig.eigenvectors().col(1);
  auto to2d = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d d = x - mean;
    return Eigen::Vector2d(d.dot(ax), d.dot(ay));
  };
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto& p : pairs)
    for (const auto& q : {to2d(p.gt.translation), to2d(p.est.translation)}) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  const double extent = std::max(1e-9, (hi - lo).maxCoeff());
  const int margin = 40;
  const double s = (size_px - 2 * margin) / extent;
  auto px = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector2d q = (to2d(x) - lo) * s;
    return cv::Point(margin + static_cast<int>(q.x()), size_px - margin - static_cast<int>(q.y()));
  };
  cv::Mat img(size_px, size_px, CV_8UC3, cv::Scalar(255, 255, 255));
  for (const auto& p : pairs)
    cv::line(img, px(p.gt.translation), px(p.est.translation), cv::Scalar(80, 80, 230), 1,
             cv::LINE_AA);
  // Pairs far apart in time belong to different sequences (several nodes' keyframes in one
  // file): a gap of over 20 median steps starts a new track instead of joining them.
  std::vector<double> steps;
  for (size_t i = 1; i < pairs.size(); ++i) steps.push_back(pairs[i].timestamp_s - pairs[i - 1].timestamp_s);
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  const double max_step = 20 * std::max(1e-6, steps[steps.size() / 2]);
  for (size_t i = 1; i < pairs.size(); ++i) {
    if (pairs[i].timestamp_s - pairs[i - 1].timestamp_s > max_step) continue;
    cv::line(img, px(pairs[i - 1].gt.translation), px(pairs[i].gt.translation),
             cv::Scalar(40, 40, 40), 2, cv::LINE_AA);
    cv::line(img, px(pairs[i - 1].est.translation), px(pairs[i].est.translation),
             cv::Scalar(220, 120, 20), 2, cv::LINE_AA);
  }
  cv::putText(img, title, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(img, "ground truth", {10, size_px - 28}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  cv::putText(img, "estimate", {10, size_px - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(220, 120, 20), 1, cv::LINE_AA);
  cv::putText(img, "error", {130, size_px - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(80, 80, 230), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) return Status::Error("cannot write plot " + png_path);
  return Status::Ok();
}

}  // namespace dslam::common
