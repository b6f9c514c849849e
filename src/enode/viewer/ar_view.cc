#include "enode/viewer/ar_view.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "enode/ar/ar_renderer.h"

namespace dslam::enode {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.45;
constexpr int kLinePx = 18;
constexpr size_t kMaxLivePoses = 256;
constexpr size_t kMaxPointsDrawn = 12000;    // more would cover the image: every k-th is drawn
const cv::Scalar kPointColour(40, 220, 40);  // as the headless frames (ar_output.cc)
const cv::Scalar kSelectedColour(0, 230, 255);

}  // namespace

std::vector<std::string> WrapText(const std::string& text, int width_px, double font_scale) {
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    const size_t bar = text.find(" | ", start);
    parts.push_back(text.substr(start, bar == std::string::npos ? std::string::npos : bar - start));
    if (bar == std::string::npos) break;
    start = bar + 3;
  }
  std::vector<std::string> lines;
  for (const std::string& part : parts) {
    const std::string joined = lines.empty() ? part : lines.back() + " | " + part;
    int baseline = 0;
    if (!lines.empty() &&
        cv::getTextSize(joined, kFont, font_scale, 1, &baseline).width <= width_px)
      lines.back() = joined;
    else
      lines.push_back(part);
  }
  return lines;
}

void ArView::SetMap(std::shared_ptr<const MapUpdate> map) {
  map_ = std::move(map);
  map_poses_.clear();
  if (!map_) return;
  for (const MapUpdate::PlacedKeyframe& k : map_->keyframes) {
    map_poses_[k.keyframe->id] = k.map_from_kf;
    live_poses_.erase(k.keyframe->id);
  }
}

std::optional<common::Sim3d> ArView::KeyframePose(common::KeyframeId id) const {
  if (auto it = map_poses_.find(id); it != map_poses_.end()) return it->second;
  if (auto it = live_poses_.find(id); it != live_poses_.end()) return it->second;
  return std::nullopt;
}

ArPicture ArView::Draw(const ArLiveFrame& frame, const ArOverlay& overlay) {
  if (!map_poses_.count(frame.keyframe)) {
    live_poses_[frame.keyframe] = frame.map_from_kf;
    while (live_poses_.size() > kMaxLivePoses) live_poses_.erase(live_poses_.begin());
  }
  ArPicture picture;
  picture.image_rows = camera_.height;
  cv::Mat image;
  cv::cvtColor(frame.grey, image, cv::COLOR_GRAY2BGR);
  if (overlay.show_points && frame.points_in_kf) {
    const std::vector<Eigen::Vector3d>& points = *frame.points_in_kf;
    const size_t stride =
        std::max<size_t>(1, (points.size() + kMaxPointsDrawn - 1) / kMaxPointsDrawn);
    for (size_t i = 0; i < points.size(); i += stride) {
      const Eigen::Vector3d p = frame.frame_from_kf * points[i];
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera_.Project(p);
      if (uv.x() < 0 || uv.y() < 0 || uv.x() >= image.cols - 1 || uv.y() >= image.rows - 1)
        continue;
      image.at<cv::Vec3b>(static_cast<int>(uv.y()), static_cast<int>(uv.x())) =
          cv::Vec3b(kPointColour[0], kPointColour[1], kPointColour[2]);
      ++picture.points_drawn;
    }
  }
  // The frame in the map through its keyframe, whose pose the map may have corrected since.
  const common::Sim3d cam_from_map =
      common::Sim3d(frame.frame_from_kf) * KeyframePose(frame.keyframe)->Inverse();
  std::vector<PlacedObject> placed;
  if (map_) {
    for (const common::VirtualObject& o : map_->objects) {
      if (o.removed) continue;
      const std::optional<common::Sim3d> anchor = KeyframePose(o.anchor);
      if (!anchor) {
        ++picture.objects_not_anchored;
        continue;
      }
      placed.push_back({o, *anchor * o.anchor_from_object});
    }
  }
  RenderObjects(image, camera_, cam_from_map, placed);
  for (const PlacedObject& p : placed) {
    const common::Sim3d cam_from_object = cam_from_map * p.map_from_object;
    ArObjectOnScreen s;
    s.object = p.object.id;
    s.owner = p.object.owner;
    s.depth = cam_from_object.translation.z();
    bool in_front = true;
    bool first = true;
    for (const Eigen::Vector3d& c : CubeCorners(p.object.size)) {
      const Eigen::Vector3d in_cam = cam_from_object * c;
      if (in_cam.z() <= 1e-6) {
        in_front = false;
        break;
      }
      const Eigen::Vector2d uv = camera_.Project(in_cam);
      s.min_u = first ? uv.x() : std::min(s.min_u, uv.x());
      s.max_u = first ? uv.x() : std::max(s.max_u, uv.x());
      s.min_v = first ? uv.y() : std::min(s.min_v, uv.y());
      s.max_v = first ? uv.y() : std::max(s.max_v, uv.y());
      first = false;
    }
    if (!in_front || s.max_u < 0 || s.max_v < 0 || s.min_u >= image.cols || s.min_v >= image.rows)
      continue;
    picture.objects.push_back(s);
    if (overlay.selected && *overlay.selected == s.object) {
      const cv::Point a(cvRound(s.min_u) - 3, cvRound(s.min_v) - 3);
      const cv::Point b(cvRound(s.max_u) + 3, cvRound(s.max_v) + 3);
      cv::rectangle(image, a, b, kSelectedColour, 1, cv::LINE_AA);
      cv::putText(image, ObjectName(s.object), a + cv::Point(0, -4), kFont, kFontScale,
                  kSelectedColour, 1, cv::LINE_AA);
    }
  }
  picture.bgr = image;
  DrawStrip(overlay, &picture);
  return picture;
}

ArPicture ArView::DrawWaiting(const std::string& message, const ArOverlay& overlay) const {
  ArPicture picture;
  picture.image_rows = camera_.height;
  picture.bgr = cv::Mat(camera_.height, camera_.width, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::putText(picture.bgr, message, cv::Point(10, camera_.height / 2), kFont, kFontScale,
              cv::Scalar(220, 220, 220), 1, cv::LINE_AA);
  DrawStrip(overlay, &picture);
  return picture;
}

void ArView::DrawStrip(const ArOverlay& overlay, ArPicture* picture) const {
  const int width = picture->bgr.cols;
  const std::vector<std::string> help = WrapText(ArInteraction::HelpLine(), width - 12, kFontScale);
  // Always two status lines: the window keeps its size whatever the message.
  std::vector<std::string> status = WrapText(overlay.status, width - 12, kFontScale);
  status.resize(2);
  const int lines = static_cast<int>(help.size() + status.size());
  cv::Mat strip(lines * kLinePx + 8, width, CV_8UC3, cv::Scalar(30, 30, 30));
  int y = 4 + kLinePx - 5;
  for (const std::string& line : help) {
    cv::putText(strip, line, cv::Point(6, y), kFont, kFontScale, cv::Scalar(235, 235, 235), 1,
                cv::LINE_AA);
    y += kLinePx;
  }
  for (const std::string& line : status) {
    cv::putText(strip, line, cv::Point(6, y), kFont, kFontScale, cv::Scalar(150, 220, 255), 1,
                cv::LINE_AA);
    y += kLinePx;
  }
  cv::vconcat(picture->bgr, strip, picture->bgr);
}

}  // namespace dslam::enode
