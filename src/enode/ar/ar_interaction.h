// What the AR window's mouse and keys mean (enode --ar-window), without the window: events
// in, requests out, and the selection. Pure and single-threaded (the window thread owns it),
// so it is tested without a display.
//
//   left click        on an own cube: selects it; elsewhere: place a cube on the surface there
//   d / Delete        remove the selected cube (by default the newest own one)
//   + / -             make it bigger / smaller
//   Tab               select the next older own cube (wraps round)
//   h                 semi-dense points on / off
//   q / Esc           close the window
//
// Only the node's own cubes can be selected, removed or resized: a peer's cube belongs to
// its owner. Requests are only wishes: the collaboration thread carries them out (ar_edit.h)
// and the objects it then reports (OnObjects) are what counts.
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "common/map/map_types.h"

namespace dslam::enode {

struct ArPlaceRequest {
  Eigen::Vector2d pixel;  // image coordinates of the click
};
struct ArRemoveRequest {
  uint64_t object = 0;
};
struct ArResizeRequest {
  uint64_t object = 0;
  double factor = 1.0;  // new size = factor * size
};
using ArRequest = std::variant<ArPlaceRequest, ArRemoveRequest, ArResizeRequest>;

// A cube as the window drew it: its projection's bounding box and depth.
struct ArObjectOnScreen {
  uint64_t object = 0;
  uint32_t owner = 0;
  double min_u = 0, min_v = 0, max_u = 0, max_v = 0;
  double depth = 0;  // of its origin in the camera
};

// Key codes as cv::waitKeyEx reports them (Qt and GTK backends: X keysyms for special keys).
namespace ar_keys {
constexpr int kTab = 9;
constexpr int kEscape = 27;
constexpr int kDelete = 0xffff;  // X keysym Delete
constexpr int kAsciiDelete = 127;
constexpr int kKeypadPlus = 0xffab;   // X keysym KP_Add
constexpr int kKeypadMinus = 0xffad;  // X keysym KP_Subtract
}  // namespace ar_keys

struct ArInteractionOptions {
  double resize_factor = 1.25;  // per + / - press
};

class ArInteraction {
 public:
  explicit ArInteraction(uint32_t own_node, ArInteractionOptions options = {})
      : own_node_(own_node), options_(options) {}

  // A left click at `pixel`; `own_on_screen` are the own cubes drawn in the frame clicked on.
  std::optional<ArRequest> OnClick(const Eigen::Vector2d& pixel,
                                   const std::vector<ArObjectOnScreen>& own_on_screen);
  // A key (cv::waitKeyEx code; -1 = none).
  std::optional<ArRequest> OnKey(int key);
  // Every object the node knows now (own and peers', removed ones flagged).
  void OnObjects(const std::vector<common::VirtualObject>& objects);
  // The collaboration thread placed the cube this window asked for: it becomes the selection.
  void OnPlaced(uint64_t object);

  // The cube that d, + and - act on: the one picked last if it still exists, else the newest
  // own one.
  std::optional<uint64_t> selected() const;
  bool show_points() const { return show_points_; }
  bool close_requested() const { return close_requested_; }
  int own_objects() const { return static_cast<int>(own_.size()); }

  static std::string HelpLine();

 private:
  uint32_t own_node_;
  ArInteractionOptions options_;
  std::vector<uint64_t> own_;       // alive own cubes, oldest first (ids grow)
  std::set<uint64_t> removing_;     // asked to remove: never shown as alive again
  std::optional<uint64_t> picked_;  // chosen by click, Tab or placement
  bool show_points_ = true;
  bool close_requested_ = false;
};

// "node:counter" for an object id (owner in the high 32 bits).
std::string ObjectName(uint64_t object);

}  // namespace dslam::enode
