#include "common/features/keyframe_match.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/geometry/umeyama.h"

namespace dslam::common {
namespace {

Status CheckKeyframe(const Keyframe& kf) {
  if (kf.descriptor_type == DescriptorType::kNone)
    return Status::Error("keyframe " + kf.id.ToString() + " has no descriptors");
  if (kf.descriptors.rows != static_cast<int>(kf.features.size()))
    return Status::Error("keyframe " + kf.id.ToString() +
                         ": descriptor rows differ from feature count");
  return Status::Ok();
}

}  // namespace

Status KeyframeMatchOptions::Check() const {
  DSLAM_RETURN_IF_ERROR(match.Check());
  DSLAM_RETURN_IF_ERROR(ransac.Check());
  if (min_matches < 3) return Status::Error("keyframe match: min_matches must be >= 3");
  if (!(max_rotation_disagreement_deg > 0.0 && max_relative_translation_disagreement > 0.0 &&
        max_log_scale_disagreement > 0.0))
    return Status::Error("keyframe match: disagreement bounds must be positive");
  return Status::Ok();
}

double MedianFeatureDepth(const Keyframe& kf) {
  if (kf.features.empty()) return 0.0;
  std::vector<float> z;
  z.reserve(kf.features.size());
  for (const Feature& f : kf.features) z.push_back(f.point_in_kf.z());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

Result<KeyframeSim3> EstimateKeyframeSim3(const Keyframe& a, const Keyframe& b,
                                          const KeyframeMatchOptions& options,
                                          const std::vector<FeatureMatch>& given_matches) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  DSLAM_RETURN_IF_ERROR(CheckKeyframe(a));
  DSLAM_RETURN_IF_ERROR(CheckKeyframe(b));
  if (a.descriptor_type != b.descriptor_type)
    return Status::Error("keyframe match: descriptor types differ");
  std::vector<FeatureMatch> matches = given_matches;
  if (matches.empty()) {
    Result<std::vector<FeatureMatch>> m =
        MatchDescriptors(a.descriptors, b.descriptors, a.descriptor_type, options.match);
    if (!m.ok()) return m.status();
    matches = std::move(*m);
  }
  if (static_cast<int>(matches.size()) < options.min_matches)
    return Status::Error("keyframe match: " + std::to_string(matches.size()) +
                         " matches between " + a.id.ToString() + " and " + b.id.ToString());
  std::vector<Eigen::Vector3d> pa, pb;
  pa.reserve(matches.size());
  pb.reserve(matches.size());
  for (const FeatureMatch& m : matches) {
    if (m.query < 0 || m.query >= static_cast<int>(a.features.size()) || m.train < 0 ||
        m.train >= static_cast<int>(b.features.size()))
      return Status::Error("keyframe match: match index out of range");
    pa.push_back(a.features[m.query].point_in_kf.cast<double>());
    pb.push_back(b.features[m.train].point_in_kf.cast<double>());
  }
  Result<RansacSim3Result> r = EstimateSim3Ransac(pa, pb, options.ransac);
  if (!r.ok()) return r.status().WithContext(a.id.ToString() + " -> " + b.id.ToString());
  KeyframeSim3 out;
  out.b_from_a = r->b_from_a;
  out.rms_relative_error = r->rms_relative_error;
  out.matches = static_cast<int>(matches.size());
  for (int i : r->inliers) {
    out.inlier_pairs.emplace_back(matches[i].query, matches[i].train);
    out.inlier_points_a.push_back(pa[i]);
    out.inlier_points_b.push_back(pb[i]);
  }
  return out;
}

Result<KeyframeSim3> EstimateKeyframeSim3Bidirectional(const Keyframe& a, const Keyframe& b,
                                                       const KeyframeMatchOptions& options) {
  // Both directions' matches from one distance matrix; a direction whose matches are empty
  // goes through EstimateKeyframeSim3's own matching (the same empty result and message).
  DSLAM_RETURN_IF_ERROR(options.Check());
  DSLAM_RETURN_IF_ERROR(CheckKeyframe(a));
  DSLAM_RETURN_IF_ERROR(CheckKeyframe(b));
  if (a.descriptor_type != b.descriptor_type)
    return Status::Error("keyframe match: descriptor types differ");
  Result<BidirectionalMatches> both =
      MatchDescriptorsBothWays(a.descriptors, b.descriptors, a.descriptor_type, options.match);
  if (!both.ok()) return both.status();
  Result<KeyframeSim3> ab = EstimateKeyframeSim3(a, b, options, both->query_to_train);
  if (!ab.ok()) return ab.status();
  Result<KeyframeSim3> ba = EstimateKeyframeSim3(b, a, options, both->train_to_query);
  if (!ba.ok()) return ba.status();

  // b_from_a * a_from_b must be the identity, up to noise.
  const Sim3d loop = ab->b_from_a * ba->b_from_a;
  const double depth_b = std::max(MedianFeatureDepth(b), 1e-9);
  const double rot_deg = RotationAngle(loop.rotation) * 180.0 / M_PI;
  const double trans_rel = loop.translation.norm() / depth_b;
  const double log_scale = std::abs(std::log(loop.scale));
  if (rot_deg > options.max_rotation_disagreement_deg ||
      trans_rel > options.max_relative_translation_disagreement ||
      log_scale > options.max_log_scale_disagreement)
    return Status::Error("keyframe match: directions disagree (" + std::to_string(rot_deg) +
                         " deg, " + std::to_string(trans_rel) + " rel. translation, " +
                         std::to_string(log_scale) + " log scale)");

  // Union of both inlier sets (as a->b pairs), re-estimated together.
  KeyframeSim3 out = *ab;
  for (size_t i = 0; i < ba->inlier_pairs.size(); ++i) {
    const std::pair<int, int> p(ba->inlier_pairs[i].second, ba->inlier_pairs[i].first);
    if (std::find(out.inlier_pairs.begin(), out.inlier_pairs.end(), p) != out.inlier_pairs.end())
      continue;
    out.inlier_pairs.push_back(p);
    out.inlier_points_a.push_back(ba->inlier_points_b[i]);
    out.inlier_points_b.push_back(ba->inlier_points_a[i]);
  }
  const Result<Sim3d> joint =
      AlignUmeyama(out.inlier_points_a, out.inlier_points_b, options.ransac.estimate_scale);
  if (joint.ok() && joint->IsFinite()) {
    const std::vector<int> keep = Sim3Inliers(*joint, out.inlier_points_a, out.inlier_points_b,
                                              options.ransac.relative_threshold);
    if (keep.size() >= ab->inlier_pairs.size()) {
      out.b_from_a = *joint;
      KeyframeSim3 kept = out;
      kept.inlier_pairs.clear();
      kept.inlier_points_a.clear();
      kept.inlier_points_b.clear();
      for (int i : keep) {
        kept.inlier_pairs.push_back(out.inlier_pairs[i]);
        kept.inlier_points_a.push_back(out.inlier_points_a[i]);
        kept.inlier_points_b.push_back(out.inlier_points_b[i]);
      }
      out = std::move(kept);
    }
  }
  double sum = 0.0;
  for (size_t i = 0; i < out.inlier_points_a.size(); ++i)
    sum += (out.inlier_points_b[i] - out.b_from_a * out.inlier_points_a[i]).squaredNorm() /
           std::max(out.inlier_points_b[i].squaredNorm(), 1e-18);
  out.rms_relative_error = std::sqrt(sum / std::max<size_t>(out.inlier_points_a.size(), 1));
  return out;
}

}  // namespace dslam::common
