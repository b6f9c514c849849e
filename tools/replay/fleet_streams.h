// Recorded keyframe streams for dslam-replay (docs/backend.md, "Fleet scale"): what a real
// mnode persisted with --state-dir (mnode/state/state_store.h) while real enodes ran, one
// stream per recorded node, plus a manifest that says where each stream was recorded:
//   # node place groundtruth        (one stream a line; '#' starts a comment)
//   1 seed1 S01-A-0-seed1/groundtruth.txt
// Streams of one place share the world (they overlap); streams of different places never
// do. Relative ground-truth paths are relative to the manifest's folder.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/io/trajectory_io.h"
#include "common/map/map_types.h"

namespace dslam::tools {

struct RecordedStream {
  uint32_t node = 0;                           // node id in the recording
  std::string place;                           // streams of one place overlap
  std::string groundtruth;                     // path of the TUM ground truth ("" = none)
  common::Trajectory truth;                    // world_from_cam of the recorded sequence
  std::vector<common::KeyframePtr> keyframes;  // in recorded (creation) order
  // Latest optimised map_from_kf of every keyframe (the final pose graph; a keyframe's own
  // pose where the graph has none) and the graph's edges.
  std::map<common::KeyframeId, common::Sim3d> poses;
  std::vector<common::PoseGraphEdge> edges;
  // The stream's own first-map keyframe trajectory (map coordinates), for scoring.
  common::Trajectory OwnTrajectory() const;
};

// Reads a recording mnode's --state-dir. `manifest` "" = DIR/streams.txt when it exists,
// else every node its own place without ground truth.
common::Result<std::vector<RecordedStream>> LoadStreams(const std::string& state_dir,
                                                        const std::string& manifest = "");

}  // namespace dslam::tools
