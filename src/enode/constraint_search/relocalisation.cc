#include "enode/constraint_search/relocalisation.h"

#include <unordered_map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "common/core/logging.h"

namespace dslam::enode {

using common::Result;
using common::Status;

Status RelocaliserOptions::Check() const {
  DSLAM_RETURN_IF_ERROR(features.Check());
  if (max_candidates < 1) return Status::Error("relocaliser: max_candidates must be >= 1");
  if (min_database_matches < 4 || min_inliers < 4)
    return Status::Error("relocaliser: needs at least 4 matches/inliers");
  if (!(reprojection_error_px > 0.0) || pnp_iterations < 1 ||
      !(pnp_confidence > 0.0 && pnp_confidence < 1.0))
    return Status::Error("relocaliser: bad PnP RANSAC settings");
  return Status::Ok();
}

Result<Relocalisation> Relocalise(const cv::Mat& image, const common::PinholeCamera& camera,
                                  const common::KeyframeDatabase& database,
                                  const std::vector<common::KeyframePtr>& keyframes,
                                  const RelocaliserOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  DSLAM_RETURN_IF_ERROR(camera.Check());
  if (options.features.type != database.options().type)
    return Status::Error("relocaliser: feature type differs from the database's");
  Result<common::ExtractedFeatures> frame = common::DetectAndDescribe(image, options.features);
  if (!frame.ok()) return frame.status();
  Result<std::vector<common::KeyframeMatches>> hits =
      database.Query(frame->descriptors, options.min_database_matches);
  if (!hits.ok()) return hits.status();

  std::unordered_map<common::KeyframeId, const common::Keyframe*> by_id;
  for (const common::KeyframePtr& kf : keyframes)
    if (kf) by_id[kf->id] = kf.get();

  std::optional<Relocalisation> best;
  int tried = 0;
  const cv::Mat k = camera.CvK();
  for (const common::KeyframeMatches& hit : *hits) {
    if (tried >= options.max_candidates) break;
    const auto it = by_id.find(hit.id);
    if (it == by_id.end()) continue;
    const common::Keyframe& kf = *it->second;
    ++tried;
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image_points;
    for (const common::FeatureMatch& m : hit.matches) {
      if (m.train >= static_cast<int>(kf.features.size())) continue;
      const Eigen::Vector3f& p = kf.features[m.train].point_in_kf;
      const Eigen::Vector2f& px = frame->features[m.query].px;
      object.emplace_back(p.x(), p.y(), p.z());
      image_points.emplace_back(px.x(), px.y());
    }
    if (static_cast<int>(object.size()) < options.min_inliers) continue;
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    const bool ok = cv::solvePnPRansac(object, image_points, k, cv::noArray(), rvec, tvec,
                                       false, options.pnp_iterations,
                                       static_cast<float>(options.reprojection_error_px),
                                       options.pnp_confidence, inliers, cv::SOLVEPNP_EPNP);
    if (!ok || static_cast<int>(inliers.size()) < options.min_inliers) continue;
    // Refine on the inliers (Levenberg-Marquardt from the RANSAC estimate).
    std::vector<cv::Point3f> in_obj;
    std::vector<cv::Point2f> in_img;
    for (int i : inliers) {
      in_obj.push_back(object[i]);
      in_img.push_back(image_points[i]);
    }
    cv::solvePnPRefineLM(in_obj, in_img, k, cv::noArray(), rvec, tvec);
    if (best && static_cast<int>(inliers.size()) <= best->inliers) continue;
    cv::Mat r_cv;
    cv::Rodrigues(rvec, r_cv);
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    cv::cv2eigen(r_cv, r);
    cv::cv2eigen(tvec, t);
    Relocalisation out;
    out.keyframe = kf.id;
    out.frame_from_kf = common::Rigid3d(Eigen::Quaterniond(r), t);
    out.map_from_frame = kf.map_from_kf * common::Sim3d(out.frame_from_kf.Inverse());
    out.inliers = static_cast<int>(inliers.size());
    best = out;
  }
  if (!best)
    return Status::Error("relocaliser: no keyframe among " + std::to_string(tried) +
                         " candidates gave a pose with " + std::to_string(options.min_inliers) +
                         " inliers");
  best->candidates_tried = tried;
  DSLAM_VLOG(1, "constraint_search") << "relocalised against " << best->keyframe.ToString()
                                     << " with " << best->inliers << " inliers";
  return *best;
}

}  // namespace dslam::enode
