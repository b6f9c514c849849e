// Scoring the merges an mnode ordered for a replayed fleet (docs/backend.md, "Fleet
// scale"). Agents a and b replay streams s(a), s(b) under start transforms A_a, A_b
// (replayed map from recorded map). The mnode's merge estimates T = map_a_from_map_b
// between the replayed maps; A_a^-1 * T * A_b is then its estimate between the recorded
// maps, scored as every merge is (DESIGN.md, "How to score a merge"; common::ScoreMerge):
// G_i aligns recorded stream i's own keyframe trajectory to its ground truth, and
// E = G_s(a) * (A_a^-1 T A_b) * G_s(b)^-1 is the identity for a perfect merge.
// A merge is wrong when its agents replay streams of different places (they share
// nothing), or when E turns by more than max_rotation_deg or moves the ground-truth
// centroid of the keyframes behind the merge by more than max_translation_m.
// Expected pairs: agent pairs whose streams share a place (a perfect mnode ends with each
// place's agents in one merged map). Merged pairs: expected pairs joined, directly or
// through other agents, by the right merges alone.
#pragma once

#include <string>
#include <vector>

#include "experiment/collab_run.h"
#include "replay/fleet_plan.h"

namespace dslam::tools {

struct FleetScoreOptions {
  double max_rotation_deg = 5.0;
  double max_translation_m = 0.05;
};

struct ScoredMerge {
  double t_s = 0;
  uint32_t a = 0, b = 0;
  bool same_place = false;
  bool scored = false;  // an error was computed (same place, ground truth known)
  double rotation_deg = 0, translation_m = 0, scale_error = 0;
  bool wrong = false;
  std::string why;  // for a wrong merge
};

struct FleetScore {
  int expected_pairs = 0;
  int merged_pairs = 0;
  int wrong_merges = 0;
  std::vector<ScoredMerge> merges;
};

common::Result<FleetScore> ScoreFleet(const std::vector<RecordedStream>& streams,
                                      const std::vector<AgentPlan>& agents,
                                      const std::vector<MergeEvent>& merges,
                                      const FleetScoreOptions& options = {});

}  // namespace dslam::tools
