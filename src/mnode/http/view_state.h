// What the mnode's web view shows (docs/viewer.md, "mnode web view"): the live status, every
// node's keyframe positions, the merges ordered so far and the recent event log, laid out as
// one JSON document. The app fills an MnodeView from snapshots (no lock held while this runs);
// ViewJson lays the maps out in panels: the maps joined by merges in one frame (the lowest
// node's), every other map in its own, each seen from "above" (its two main directions).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/geometry/sim3.h"
#include "mnode/status/status_report.h"

namespace dslam::mnode {

struct ViewKeyframe {
  uint32_t map = 0;  // the map id of the keyframe (node, or a sub-map of it)
  uint32_t local = 0;
  double timestamp_s = 0;
  Eigen::Vector3d position_in_map = Eigen::Vector3d::Zero();  // latest pose graph's, else its own
};

struct ViewMerge {
  double t_s = 0;  // since the mnode started
  uint32_t node_a = 0, node_b = 0;
  common::Sim3d map_a_from_map_b;
};

// Per node, filled by the web server between snapshots (rates need two of them).
struct NodeActivity {
  double bytes_per_s = 0;
  double last_keyframe_age_s =
      -1;  // wall-clock seconds since its keyframe count last grew; -1 none
};

struct MnodeView {
  MnodeStatus status;
  std::map<uint32_t, std::vector<ViewKeyframe>> keyframes;  // by owning node, arrival order
  std::vector<ViewMerge> merges;                            // in the order they were ordered
  std::map<uint32_t, NodeActivity> activity;                // by node
  std::vector<std::string> events;  // the last lines of events.jsonl, each one JSON object
};

struct ViewPoint {
  double x = 0, y = 0;
  uint32_t node = 0, map = 0;
};

struct ViewPanel {
  std::vector<uint32_t> maps;  // map ids shown, the frame's map first
  bool merged = false;         // more than one node's map in one frame
  std::vector<ViewPoint> points;
};

// Groups maps by merges and projects every keyframe position into its panel's plane.
std::vector<ViewPanel> LayoutPanels(const MnodeView& view);
std::string ViewJson(const MnodeView& view);

}  // namespace dslam::mnode
