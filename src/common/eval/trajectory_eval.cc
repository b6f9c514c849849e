#include "common/eval/trajectory_eval.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "common/geometry/umeyama.h"

namespace dslam::common {

Result<Alignment> ParseAlignment(const std::string& name) {
  if (name == "none") return Alignment::kNone;
  if (name == "se3") return Alignment::kSe3;
  if (name == "sim3") return Alignment::kSim3;
  return Status::Error("unknown alignment '" + name + "' (sim3, se3, none)");
}

std::vector<PosePair> Associate(const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  std::vector<PosePair> pairs;
  if (gt.empty()) return pairs;
  std::vector<size_t> order(gt.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return gt[a].timestamp_s < gt[b].timestamp_s; });
  std::vector<bool> used(gt.size(), false);
  for (const auto& e : est) {
    auto it = std::lower_bound(order.begin(), order.end(), e.timestamp_s,
                               [&](size_t i, double t) { return gt[i].timestamp_s < t; });
    size_t best = gt.size();
    double best_dt = max_dt_s;
    for (auto c : {it, it == order.begin() ? it : it - 1}) {
      if (c == order.end()) continue;
      const double dt = std::abs(gt[*c].timestamp_s - e.timestamp_s);
      if (dt <= best_dt && !used[*c]) {
        best_dt = dt;
        best = *c;
      }
    }
    if (best == gt.size()) continue;
    used[best] = true;
    pairs.push_back({e.timestamp_s, gt[best].world_from_cam, e.world_from_cam});
  }
  return pairs;
}

ErrorStats ComputeStats(const std::vector<double>& errors) {
  ErrorStats s;
  s.matched = static_cast<int>(errors.size());
  if (errors.empty()) return s;
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0, sum_sq = 0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.std = std::sqrt(std::max(0.0, sum_sq / n - s.mean * s.mean));
  s.min = sorted.front();
  s.max = sorted.back();
  const size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

namespace {
Result<Sim3d> Align(const std::vector<PosePair>& pairs, Alignment alignment) {
  if (alignment == Alignment::kNone) return Sim3d();
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& p : pairs) {
    src.push_back(p.est.translation);
    dst.push_back(p.gt.translation);
  }
  return AlignUmeyama(src, dst, alignment == Alignment::kSim3);
}

// The scale a monocular estimate is scored at: the Sim(3) alignment's, 1 for SE(3) or none.
Result<double> AlignmentScale(const std::vector<PosePair>& pairs, Alignment alignment) {
  if (alignment != Alignment::kSim3) return 1.0;
  auto align = Align(pairs, alignment);
  if (!align.ok()) return align.status();
  return align->scale;
}
}  // namespace

Result<AteResult> ComputeAte(const std::vector<PosePair>& pairs, Alignment alignment) {
  if (pairs.empty()) return Status::Error("no associated poses (check timestamps)");
  if (alignment != Alignment::kNone && pairs.size() < 3)
    return Status::Error("alignment needs at least 3 associated poses");
  auto align = Align(pairs, alignment);
  if (!align.ok()) return align.status();
  AteResult r;
  r.gt_from_est = *align;
  for (const auto& p : pairs) {
    const Sim3d aligned = r.gt_from_est * Sim3d(p.est);
    PosePair a = p;
    a.est = aligned.ToRigid();
    r.errors.push_back((a.est.translation - p.gt.translation).norm());
    r.pairs.push_back(a);
  }
  r.stats = ComputeStats(r.errors);
  return r;
}

Result<RpeResult> ComputeRpe(const std::vector<PosePair>& pairs, int delta, Alignment alignment) {
  if (delta < 1) return Status::Error("RPE delta must be >= 1");
  if (pairs.size() <= static_cast<size_t>(delta))
    return Status::Error("RPE needs more poses than the delta");
  const Result<double> scale = AlignmentScale(pairs, alignment);
  if (!scale.ok()) return scale.status();
  std::vector<double> trans, rot;
  for (size_t i = 0; i + delta < pairs.size(); ++i) {
    const Rigid3d gt_rel = pairs[i].gt.Inverse() * pairs[i + delta].gt;
    Rigid3d est_rel = pairs[i].est.Inverse() * pairs[i + delta].est;
    est_rel.translation *= *scale;
    const Rigid3d err = gt_rel.Inverse() * est_rel;
    trans.push_back(err.translation.norm());
    rot.push_back(RotationAngle(err.rotation) * 180.0 / M_PI);
  }
  return RpeResult{ComputeStats(trans), ComputeStats(rot)};
}

Result<std::vector<ScaleSegment>> ComputeScaleProfile(const std::vector<PosePair>& pairs,
                                                      double min_length, Alignment alignment) {
  if (!(min_length > 0)) return Status::Error("scale segments need a positive length");
  if (pairs.size() < 3) return Status::Error("a scale profile needs at least 3 poses");
  const Result<double> scale = AlignmentScale(pairs, alignment);
  if (!scale.ok()) return scale.status();
  std::vector<ScaleSegment> out;
  ScaleSegment seg;
  double path = 0;  // ground truth, along the segment
  for (size_t i = 1; i < pairs.size(); ++i) {
    path += (pairs[i].gt.translation - pairs[i - 1].gt.translation).norm();
    seg.last = static_cast<int>(i);
    if (path < min_length && i + 1 < pairs.size()) continue;
    // Chords, not summed steps: jitter in the estimate does not lengthen them.
    const PosePair& a = pairs[seg.first];
    const PosePair& b = pairs[seg.last];
    seg.gt_length = (b.gt.translation - a.gt.translation).norm();
    if (seg.gt_length > 0) {
      seg.ratio = *scale * (b.est.translation - a.est.translation).norm() / seg.gt_length;
      out.push_back(seg);
    }
    seg = ScaleSegment();
    seg.first = static_cast<int>(i);
    path = 0;
  }
  if (out.empty()) return Status::Error("the ground truth does not move");
  return out;
}

std::string ToJson(const ErrorStats& s) {
  std::ostringstream out;
  out.precision(9);
  out << "{\"rmse\": " << s.rmse << ", \"mean\": " << s.mean << ", \"median\": " << s.median
      << ", \"std\": " << s.std << ", \"min\": " << s.min << ", \"max\": " << s.max
      << ", \"matched\": " << s.matched << "}";
  return out.str();
}

}  // namespace dslam::common
