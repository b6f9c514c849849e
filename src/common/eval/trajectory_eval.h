// Trajectory scoring: association by timestamp, Umeyama alignment (Sim(3) for monocular),
// absolute trajectory error and relative pose error.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/geometry/sim3.h"
#include "common/io/trajectory_io.h"

namespace dslam::common {

enum class Alignment { kNone, kSe3, kSim3 };
Result<Alignment> ParseAlignment(const std::string& name);

struct PosePair {
  double timestamp_s;
  Rigid3d gt;   // world_from_cam, ground truth
  Rigid3d est;  // world_from_cam, estimate
};

// Pairs every estimate with the ground-truth pose nearest in time, within max_dt_s; each
// ground-truth pose is used at most once.
std::vector<PosePair> Associate(const Trajectory& gt, const Trajectory& est, double max_dt_s);

struct ErrorStats {
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
  int matched = 0;
};
ErrorStats ComputeStats(const std::vector<double>& errors);

struct AteResult {
  ErrorStats stats;
  Sim3d gt_from_est;            // the alignment applied to the estimate
  std::vector<double> errors;   // per pair, metres
  std::vector<PosePair> pairs;  // aligned estimate
};

// Needs >= 3 pairs for SE(3)/Sim(3) alignment.
Result<AteResult> ComputeAte(const std::vector<PosePair>& pairs, Alignment alignment);

struct RpeResult {
  ErrorStats translation;  // metres (after the scale of the Sim(3) alignment)
  ErrorStats rotation_deg;
};
// Relative pose error over pose pairs `delta` entries apart in the associated list. For
// monocular estimates the estimate is first scaled by the Sim(3) alignment's scale.
Result<RpeResult> ComputeRpe(const std::vector<PosePair>& pairs, int delta, Alignment alignment);

// Where a monocular estimate's scale drifts: the associated poses cut into consecutive
// segments of at least `min_length` metres of ground-truth path (the last one may be
// shorter), and per segment the distance between its first and last estimated pose, times
// the scale of one `alignment` over all pairs (Sim(3); 1 for SE(3) or none), over the true
// distance. A trajectory with a consistent scale gives 1 everywhere; one whose scale grows
// through a turn gives ratios that rise there.
struct ScaleSegment {
  int first = 0, last = 0;  // indices into the associated pairs
  double gt_length = 0;     // metres between the segment's first and last true pose
  double ratio = 1;         // estimated (aligned) / true distance
};
Result<std::vector<ScaleSegment>> ComputeScaleProfile(const std::vector<PosePair>& pairs,
                                                      double min_length, Alignment alignment);

std::string ToJson(const ErrorStats& stats);

}  // namespace dslam::common
