// Relocalisation after a tracking loss, as tests/integration/enode/relocalisation_test.cc
// sets it up, run with any enode flags (e.g. --descriptor orb) and scored:
//   - jump: S01-A-0 (32 s, 15 fps) replays [0, 10) s, then [24.5, 32) s, a place 15 cm away
//     mapped in the first seconds;
//   - covered: the same with 10 black frames (a covered lens) before the jump;
//   - covered 3 s: [0, 8) s, 45 black frames, then [11, 32) s: longer than the 2 s after
//     which the node starts a sub-map, which constraint search must join to the map.
// Each scenario is one standalone enode process; its stats.json and frames.tum are read.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::tools {

struct RelocScenario {
  std::string name;
  double cut_from_s = 10.0;
  int black_frames = 0;
  double resume_at_s = 24.5;
  int expected_frames = 0;  // frames outside the cut and the cover
};

// jump, covered, covered 3 s.
std::vector<RelocScenario> DefaultRelocScenarios();

struct RelocRunOptions {
  std::string bin_dir;
  std::string out_dir;
  std::vector<std::string> enode_args;
  int seed = 1;  // scene seed
  std::vector<RelocScenario> scenarios = DefaultRelocScenarios();
};

struct RelocOutcome {
  RelocScenario scenario;
  int exit_code = 0;
  int relocalisations = 0, submaps = 0, submap_joins = 0, tracking_lost = 0;
  int matched_frames = 0;  // frames.tum poses with ground truth
  double ate_m = -1, path_m = 0;
  // The test's bar: every frame after the gap tracked (2 spare; 10 for a sub-map, whose
  // two-view start takes a few), frames ATE below 0.5 % of the path, and the loss resolved
  // (a relocalisation, or a sub-map joined to the map).
  bool ok = false;
};

common::Result<std::vector<RelocOutcome>> RunRelocalisation(const RelocRunOptions& options);

std::string FormatRelocalisation(const std::vector<RelocOutcome>& outcomes);

}  // namespace dslam::tools
