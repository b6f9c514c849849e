#include "enode/ar/ar_interaction.h"

#include <algorithm>
#include <cctype>

namespace dslam::enode {

std::optional<ArRequest> ArInteraction::OnClick(
    const Eigen::Vector2d& pixel, const std::vector<ArObjectOnScreen>& own_on_screen) {
  constexpr double kMarginPx = 3.0;
  const ArObjectOnScreen* hit = nullptr;
  for (const ArObjectOnScreen& o : own_on_screen) {
    if (std::find(own_.begin(), own_.end(), o.object) == own_.end()) continue;
    if (pixel.x() < o.min_u - kMarginPx || pixel.x() > o.max_u + kMarginPx ||
        pixel.y() < o.min_v - kMarginPx || pixel.y() > o.max_v + kMarginPx)
      continue;
    if (!hit || o.depth < hit->depth) hit = &o;  // the front-most cube under the cursor
  }
  if (hit) {
    picked_ = hit->object;
    return std::nullopt;
  }
  return ArPlaceRequest{pixel};
}

std::optional<ArRequest> ArInteraction::OnKey(int key) {
  if (key < 0) return std::nullopt;
  if (key < 128 && std::isalpha(key)) key = std::tolower(key);
  switch (key) {
    case 'h':
      show_points_ = !show_points_;
      return std::nullopt;
    case 'q':
    case ar_keys::kEscape:
      close_requested_ = true;
      return std::nullopt;
    case ar_keys::kTab: {
      if (own_.empty()) return std::nullopt;
      const auto it = std::find(own_.begin(), own_.end(), *selected());
      picked_ = it == own_.begin() ? own_.back() : *(it - 1);
      return std::nullopt;
    }
    default:
      break;
  }
  const std::optional<uint64_t> target = selected();
  if (!target) return std::nullopt;
  switch (key) {
    case 'd':
    case ar_keys::kDelete:
    case ar_keys::kAsciiDelete:
      removing_.insert(*target);
      own_.erase(std::find(own_.begin(), own_.end(), *target));
      picked_.reset();
      return ArRemoveRequest{*target};
    case '+':
    case '=':  // the + key without shift
    case ar_keys::kKeypadPlus:
      return ArResizeRequest{*target, options_.resize_factor};
    case '-':
    case '_':
    case ar_keys::kKeypadMinus:
      return ArResizeRequest{*target, 1.0 / options_.resize_factor};
    default:
      return std::nullopt;
  }
}

void ArInteraction::OnObjects(const std::vector<common::VirtualObject>& objects) {
  own_.clear();
  for (const common::VirtualObject& o : objects)
    if (o.owner == own_node_ && !o.removed && !removing_.count(o.id)) own_.push_back(o.id);
  std::sort(own_.begin(), own_.end());
  own_.erase(std::unique(own_.begin(), own_.end()), own_.end());
}

void ArInteraction::OnPlaced(uint64_t object) {
  if (removing_.count(object)) return;
  if (std::find(own_.begin(), own_.end(), object) == own_.end()) {
    own_.push_back(object);
    std::sort(own_.begin(), own_.end());
  }
  picked_ = object;
}

std::optional<uint64_t> ArInteraction::selected() const {
  if (picked_ && std::find(own_.begin(), own_.end(), *picked_) != own_.end()) return picked_;
  if (!own_.empty()) return own_.back();
  return std::nullopt;
}

std::string ArInteraction::HelpLine() {
  return "click: place cube | d/Del: remove | +/-: resize | Tab: select | h: points | q/Esc: close";
}

std::string ObjectName(uint64_t object) {
  return std::to_string(object >> 32) + ":" + std::to_string(object & 0xffffffffu);
}

}  // namespace dslam::enode
