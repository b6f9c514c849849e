#include "enode/viewer/map_scene.h"

#include <algorithm>
#include <cmath>

namespace dslam::enode {

OwnerColours OwnerPalette(int slot) {
  static const OwnerColours kPalette[] = {
      {cv::Scalar(255, 110, 20), cv::Scalar(255, 190, 110)},   // own: blue
      {cv::Scalar(0, 110, 255), cv::Scalar(90, 170, 255)},     // orange
      {cv::Scalar(40, 190, 0), cv::Scalar(130, 235, 120)},     // green
      {cv::Scalar(200, 0, 200), cv::Scalar(240, 130, 240)},    // magenta
      {cv::Scalar(0, 210, 230), cv::Scalar(140, 240, 250)},    // yellow
      {cv::Scalar(200, 200, 0), cv::Scalar(240, 240, 140)},    // cyan
  };
  constexpr int n = sizeof(kPalette) / sizeof(kPalette[0]);
  return kPalette[slot <= 0 ? 0 : 1 + (slot - 1) % (n - 1)];
}

int MapScene::Slot(uint32_t owner) const {
  for (size_t i = 0; i < owners.size(); ++i)
    if (owners[i] == owner) return static_cast<int>(i);
  return static_cast<int>(owners.size());
}

const SceneBuilder::Cached& SceneBuilder::PointsOf(const common::Keyframe& kf) {
  auto it = cache_.find(kf.id);
  if (it != cache_.end()) return it->second;
  Cached c;
  const cv::Mat& d = kf.inv_depth;
  const cv::Mat& v = kf.variance;
  int valid = d.empty() ? 0 : cv::countNonZero(d > 0);
  // Every step-th pixel in both directions keeps about max_points_per_keyframe.
  int step = 1;
  while (valid / (step * step) > options_.max_points_per_keyframe) ++step;
  std::vector<double> depths;
  for (int y = 0; y < d.rows; y += step)
    for (int x = 0; x < d.cols; x += step) {
      const float id = d.at<float>(y, x);
      if (!(id > 0)) continue;
      if (!v.empty() && std::sqrt(std::max(0.f, v.at<float>(y, x))) > options_.max_relative_std * id)
        continue;
      const Eigen::Vector3d p = kf.camera.Unproject({x, y}) / id;
      c.points_in_kf.push_back(p.cast<float>());
      depths.push_back(p.z());
    }
  if (!depths.empty()) {
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    c.median_depth = depths[depths.size() / 2];
  } else if (!kf.features.empty()) {
    c.median_depth = kf.features[kf.features.size() / 2].point_in_kf.z();
  }
  return cache_.emplace(kf.id, std::move(c)).first->second;
}

MapScene SceneBuilder::Build(const MapUpdate& update,
                             const std::optional<common::Sim3d>& current_camera) {
  MapScene scene;
  scene.own_node = update.node;
  scene.owners.push_back(update.node);
  scene.current_camera = current_camera;
  std::map<common::KeyframeId, Eigen::Vector3d> centres;
  for (const MapUpdate::PlacedKeyframe& p : update.keyframes) {
    if (!p.keyframe) continue;
    if (std::find(scene.owners.begin(), scene.owners.end(), p.owner) == scene.owners.end())
      scene.owners.push_back(p.owner);
    const int slot = scene.Slot(p.owner);
    const Cached& c = PointsOf(*p.keyframe);
    const Eigen::Matrix3f r = (p.map_from_kf.scale * p.map_from_kf.rotation.toRotationMatrix()).cast<float>();
    const Eigen::Vector3f t = p.map_from_kf.translation.cast<float>();
    for (const Eigen::Vector3f& q : c.points_in_kf) {
      scene.points.push_back(r * q + t);
      scene.point_slot.push_back(static_cast<uint8_t>(slot));
    }
    scene.points_per_owner[p.owner] += static_cast<int>(c.points_in_kf.size());
    ++scene.keyframes_per_owner[p.owner];
    scene.keyframes.push_back({p.keyframe->id, p.owner, p.map_from_kf, p.keyframe->camera,
                               c.median_depth * p.map_from_kf.scale});
    centres[p.keyframe->id] = p.map_from_kf.translation;
  }
  for (const common::PoseGraphEdge& e : update.edges) {
    auto a = centres.find(e.from), b = centres.find(e.to);
    if (a != centres.end() && b != centres.end()) scene.edges.push_back({a->second, b->second});
  }
  // Keyframes gone from the map (none today) would otherwise stay cached forever.
  if (cache_.size() > 2 * update.keyframes.size() + 64) {
    std::map<common::KeyframeId, Cached> kept;
    for (const auto& p : update.keyframes)
      if (p.keyframe)
        if (auto it = cache_.find(p.keyframe->id); it != cache_.end()) kept.insert(*it);
    cache_.swap(kept);
  }
  return scene;
}

}  // namespace dslam::enode
