#include "mnode/overlap_detection/overlap_detector.h"

#include <algorithm>

#include "common/core/logging.h"

namespace dslam::mnode {

using common::KeyframeId;
using common::KeyframePtr;
using common::Status;

namespace {

// A pixel's bearing in the tangent plane (0 for a camera without a focal length: the ray
// refinement's default).
double PixelBearing(const common::PinholeCamera& camera) {
  const double f = 0.5 * (camera.fx + camera.fy);
  return f > 0 ? 1.0 / f : 0.0;
}

}  // namespace

Status OverlapDetectorOptions::Check() const {
  if (threads < 0) return Status::Error("threads must be >= 0");
  if (min_matches < 3 || min_inliers < 3 || orb_min_inliers < 3)
    return Status::Error("need at least 3 matches/inliers");
  if (!(orb_ratio > 0.0 && orb_ratio <= 1.0)) return Status::Error("orb_ratio must be in (0, 1]");
  if (candidates_per_database < 1) return Status::Error("candidates_per_database must be >= 1");
  DSLAM_RETURN_IF_ERROR(match.Check());
  return database.Check();
}

OverlapDetector::OverlapDetector(OverlapDetectorOptions options)
    : options_(std::move(options)), pool_(options_.threads) {
  CHECK(options_.Check().ok()) << options_.Check().message();
}

OverlapDetector::NodeDatabase& OverlapDetector::DatabaseFor(uint32_t node) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = databases_[node];
  if (!slot) slot = std::make_unique<NodeDatabase>();
  return *slot;
}

Status OverlapDetector::Insert(const KeyframePtr& kf) {
  NodeDatabase& db = DatabaseFor(kf->id.node);
  std::lock_guard<std::mutex> lock(mutex_);
  if (db.keyframes.count(kf->id)) return Status::Error("keyframe " + kf->id.ToString() + " already known");
  db.keyframes[kf->id] = kf;
  if (kf->descriptors.rows == 0) return Status::Ok();
  if (!db.database) {
    common::KeyframeDatabaseOptions o = options_.database;
    o.type = kf->descriptor_type;
    if (o.type == common::DescriptorType::kOrb) o.ratio = options_.orb_ratio;
    DSLAM_RETURN_IF_ERROR(o.Check().WithContext("keyframe " + kf->id.ToString()));
    db.database.emplace(o);
  }
  if (kf->descriptor_type != db.database->options().type) {
    if (!db.type_mismatch_logged) {
      db.type_mismatch_logged = true;
      DSLAM_LOG(WARNING, "overlap") << "keyframe " << kf->id.ToString()
                                    << " has other descriptors than its node's earlier keyframes: "
                                       "kept, not matched (logged once per node)";
    }
    return Status::Ok();
  }
  return db.database->Add(*kf);
}

std::vector<DetectedOverlap> OverlapDetector::MatchAgainst(const common::Keyframe& query,
                                                           const NodeDatabase& db) const {
  std::vector<DetectedOverlap> found;
  if (!db.database || db.database->options().type != query.descriptor_type) return found;
  const int min_inliers = query.descriptor_type == common::DescriptorType::kOrb
                              ? options_.orb_min_inliers
                              : options_.min_inliers;
  auto candidates = db.database->QueryKeyframe(query, options_.min_matches + 1);
  if (!candidates.ok()) return found;
  std::vector<common::KeyframeMatches> list = std::move(*candidates);
  // Same node: skip the query's own neighbourhood (consecutive keyframes always overlap).
  list.erase(std::remove_if(list.begin(), list.end(),
                            [&](const common::KeyframeMatches& m) {
                              if (m.id.node != query.id.node) return false;
                              const int64_t gap = static_cast<int64_t>(query.id.local) -
                                                  static_cast<int64_t>(m.id.local);
                              return std::abs(gap) < options_.loop_min_gap;
                            }),
             list.end());
  std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) {
    return a.matches.size() != b.matches.size() ? a.matches.size() > b.matches.size() : a.id < b.id;
  });
  if (static_cast<int>(list.size()) > options_.candidates_per_database)
    list.resize(options_.candidates_per_database);
  for (const auto& candidate : list) {
    if (static_cast<int>(candidate.matches.size()) <= options_.min_matches) continue;
    auto it = db.keyframes.find(candidate.id);
    if (it == db.keyframes.end()) continue;
    // Query descriptors are the "a" side: b_from_a = match_from_query.
    auto sim3 = common::EstimateKeyframeSim3(query, *it->second, options_.match, candidate.matches);
    if (!sim3.ok() || static_cast<int>(sim3->inlier_pairs.size()) <= min_inliers) continue;
    DetectedOverlap o;
    o.query = query.id;
    o.match = candidate.id;
    o.query_from_match = sim3->b_from_a.Inverse();
    o.matches = static_cast<int>(candidate.matches.size());
    o.inliers = static_cast<int>(sim3->inlier_pairs.size());
    o.points_in_query = sim3->inlier_points_a;
    o.points_in_match = sim3->inlier_points_b;
    o.bearing_sigma_query = PixelBearing(query.camera);
    o.bearing_sigma_match = PixelBearing(it->second->camera);
    for (const auto& [qi, mi] : sim3->inlier_pairs) {
      o.depth_sigma_query.push_back(common::FeatureDepthSigma(query, qi));
      o.depth_sigma_match.push_back(common::FeatureDepthSigma(*it->second, mi));
    }
    found.push_back(std::move(o));
  }
  return found;
}

common::Result<std::vector<DetectedOverlap>> OverlapDetector::Process(const KeyframePtr& kf) {
  if (!kf) return Status::Error("null keyframe");
  std::vector<const NodeDatabase*> dbs;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [node, db] : databases_) dbs.push_back(db.get());
  }
  std::vector<std::vector<DetectedOverlap>> per_db(dbs.size());
  if (kf->descriptors.rows > 0)
    pool_.ParallelFor(static_cast<int>(dbs.size()),
                      [&](int i) { per_db[i] = MatchAgainst(*kf, *dbs[i]); });
  std::vector<DetectedOverlap> all;
  for (auto& v : per_db)
    for (auto& o : v) all.push_back(std::move(o));
  DSLAM_RETURN_IF_ERROR(Insert(kf));
  return all;
}

KeyframePtr OverlapDetector::Find(KeyframeId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto db = databases_.find(id.node);
  if (db == databases_.end()) return nullptr;
  auto it = db->second->keyframes.find(id);
  return it == db->second->keyframes.end() ? nullptr : it->second;
}

size_t OverlapDetector::NumKeyframes(uint32_t node) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto db = databases_.find(node);
  return db == databases_.end() ? 0 : db->second->keyframes.size();
}

std::vector<uint32_t> OverlapDetector::Nodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<uint32_t> out;
  for (const auto& [node, db] : databases_) out.push_back(node);
  return out;
}

}  // namespace dslam::mnode
