#include "enode/constraint_search/constraint_search.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "common/core/logging.h"
#include "enode/constraint_search/edge_information.h"

namespace dslam::enode {

using common::Result;
using common::Status;

Status ConstraintSearchOptions::Check() const {
  DSLAM_RETURN_IF_ERROR(database.Check());
  DSLAM_RETURN_IF_ERROR(match.Check());
  DSLAM_RETURN_IF_ERROR(relocaliser.Check());
  if (max_neighbours < 0 || max_loop_candidates < 0)
    return Status::Error("constraint search: candidate counts must be >= 0");
  if (!(max_neighbour_distance > 0.0) || !(max_neighbour_angle_deg > 0.0))
    return Status::Error("constraint search: neighbour bounds must be positive");
  if (min_database_matches < 3 || min_inliers < 3)
    return Status::Error("constraint search: min_database_matches/min_inliers must be >= 3");
  if (!(min_relative_sigma > 0.0) || !(information_scale > 0.0))
    return Status::Error("constraint search: information settings must be positive");
  if (relocaliser.features.type != database.type)
    return Status::Error("constraint search: relocaliser and database feature types differ");
  return Status::Ok();
}

ConstraintSearch::ConstraintSearch(const ConstraintSearchOptions& options)
    : options_(options), database_([&] {
        const Status s = options.Check();
        CHECK(s.ok()) << s.message();
        return options.database;
      }()) {}

Status ConstraintSearch::AddKeyframe(const common::Keyframe& keyframe) {
  return database_.Add(keyframe);
}

std::optional<FoundConstraint> ConstraintSearch::Verify(const common::Keyframe& keyframe,
                                                        const common::Keyframe& other,
                                                        ConstraintKind kind) const {
  // a = other, b = the new keyframe: b_from_a = new_from_other = the edge's from_from_to.
  Result<common::KeyframeSim3> r =
      common::EstimateKeyframeSim3Bidirectional(other, keyframe, options_.match);
  if (!r.ok()) {
    DSLAM_VLOG(2, "constraint_search") << "rejected " << keyframe.id.ToString() << " - "
                                       << other.id.ToString() << ": " << r.message();
    return std::nullopt;
  }
  const int inliers = static_cast<int>(r->inlier_pairs.size());
  if (inliers < options_.min_inliers) return std::nullopt;
  FoundConstraint c;
  c.kind = kind;
  c.inliers = inliers;
  c.matches = r->matches;
  c.rms_relative_error = r->rms_relative_error;
  c.edge.from = keyframe.id;
  c.edge.to = other.id;
  c.edge.from_from_to = r->b_from_a;
  c.edge.information =
      InformationFromInliers(r->b_from_a, r->inlier_points_a, r->inlier_points_b,
                             r->rms_relative_error, options_.min_relative_sigma,
                             options_.information_scale);
  if (options_.direct_refinement) {
    const std::optional<DirectRefinement> d =
        RefineConstraintDirect(keyframe, other, r->b_from_a, options_.direct);
    if (!d) {
      DSLAM_VLOG(2, "constraint_search") << "rejected " << keyframe.id.ToString() << " - "
                                         << other.id.ToString() << ": direct alignment";
      return std::nullopt;
    }
    DSLAM_VLOG(1, "constraint_search")
        << "edge " << keyframe.id.ToString() << " - " << other.id.ToString() << ": "
        << inliers << " inliers, scale " << r->b_from_a.scale << " -> " << d->from_from_to.scale
        << " (" << d->scale_pixels << " px, information " << d->scale_information << "), direct correction "
        << d->correction << ", good " << d->good_fraction;
    c.edge.from_from_to = d->from_from_to;
    c.edge.information.topLeftCorner<6, 6>() = d->information * options_.direct_information_scale;
    c.edge.information.topRightCorner<6, 1>().setZero();
    c.edge.information.bottomLeftCorner<1, 6>().setZero();
    c.edge.information(6, 6) = d->scale_information > 0.0
                                   ? d->scale_information
                                   : std::min(c.edge.information(6, 6), options_.max_scale_information);
  }
  return c;
}

Result<std::vector<FoundConstraint>> ConstraintSearch::FindConstraints(
    const common::Keyframe& keyframe, const std::vector<common::KeyframePtr>& map,
    const std::vector<common::KeyframeId>& skip) const {
  if (keyframe.descriptor_type != options_.database.type || keyframe.features.empty())
    return Status::Error("constraint search: keyframe " + keyframe.id.ToString() +
                         " has no features of the database type");
  std::vector<FoundConstraint> out;
  std::unordered_map<common::KeyframeId, const common::Keyframe*> by_id;
  for (const common::KeyframePtr& kf : map)
    if (kf && kf->id != keyframe.id) by_id[kf->id] = kf.get();
  for (const common::KeyframeId& id : skip) by_id.erase(id);

  // Neighbours by pose.
  const double depth_map = keyframe.map_from_kf.scale * common::MedianFeatureDepth(keyframe);
  const Eigen::Vector3d centre = keyframe.map_from_kf.translation;
  const Eigen::Vector3d axis = keyframe.map_from_kf.rotation * Eigen::Vector3d::UnitZ();
  const double cos_max = std::cos(options_.max_neighbour_angle_deg * M_PI / 180.0);
  std::vector<std::pair<double, const common::Keyframe*>> near;
  for (const auto& [id, kf] : by_id) {
    const double d = (kf->map_from_kf.translation - centre).norm();
    if (d > options_.max_neighbour_distance * depth_map) continue;
    if ((kf->map_from_kf.rotation * Eigen::Vector3d::UnitZ()).dot(axis) < cos_max) continue;
    near.emplace_back(d, kf);
  }
  std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : a.second->id < b.second->id;
  });
  if (static_cast<int>(near.size()) > options_.max_neighbours) near.resize(options_.max_neighbours);
  std::unordered_set<common::KeyframeId> tried;
  for (const auto& [d, kf] : near) {
    tried.insert(kf->id);
    if (auto c = Verify(keyframe, *kf, ConstraintKind::kNeighbour)) out.push_back(*c);
  }

  // Loop-closure candidates from the database.
  Result<std::vector<common::KeyframeMatches>> hits =
      database_.QueryKeyframe(keyframe, options_.min_database_matches);
  if (!hits.ok()) return hits.status();
  int loop_candidates = 0;
  for (const common::KeyframeMatches& hit : *hits) {
    if (loop_candidates >= options_.max_loop_candidates) break;
    if (tried.count(hit.id)) continue;
    const auto it = by_id.find(hit.id);
    if (it == by_id.end()) continue;
    ++loop_candidates;
    tried.insert(hit.id);
    if (auto c = Verify(keyframe, *it->second, ConstraintKind::kLoopClosure)) {
      DSLAM_LOG(INFO, "constraint_search")
          << "loop closure " << keyframe.id.ToString() << " - " << hit.id.ToString() << " ("
          << c->inliers << " inliers)";
      out.push_back(*c);
    }
  }
  return out;
}

Result<Relocalisation> ConstraintSearch::Relocalise(const cv::Mat& image,
                                                    const common::PinholeCamera& camera,
                                                    const std::vector<common::KeyframePtr>& map) const {
  return enode::Relocalise(image, camera, database_, map, options_.relocaliser);
}

}  // namespace dslam::enode
