// The keyframe pairs behind a merge, as the mnode's events.jsonl records them ("pairs" of
// the merge event: keyframe ids "node:counter", matches, inliers).
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/map/keyframe_id.h"

namespace dslam::tools {

struct MergePair {
  common::KeyframeId a, b;
  int matches = 0, inliers = 0;
};

// The pairs of the `index`-th merge event (0 = first), strongest (most inliers) first.
common::Result<std::vector<MergePair>> ReadMergePairs(const std::string& events_path, int index = 0);

common::Result<common::KeyframeId> ParseKeyframeId(const std::string& text);

}  // namespace dslam::tools
