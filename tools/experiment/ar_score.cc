#include "experiment/ar_score.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "common/io/trajectory_io.h"
#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::tools {
namespace {

// The pose at `t` (nearest sample within 1 ms).
common::Result<common::Rigid3d> PoseAt(const common::Trajectory& gt, double t) {
  const common::StampedPose* best = nullptr;
  for (const common::StampedPose& p : gt)
    if (!best || std::abs(p.timestamp_s - t) < std::abs(best->timestamp_s - t)) best = &p;
  if (!best || std::abs(best->timestamp_s - t) > 1e-3)
    return common::Status::Error("no ground-truth pose at t = " + std::to_string(t));
  return best->world_from_cam;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace

common::Result<ArPixelScore> ScoreArObject(const ArPlacement& placement, const std::string& objects_csv,
                                           const std::string& viewer_groundtruth, uint32_t seed) {
  auto keyframes = common::ReadTumTrajectory(placement.own_keyframes);
  if (!keyframes.ok()) return keyframes.status();
  auto placer_gt = common::ReadTumTrajectory(placement.groundtruth);
  if (!placer_gt.ok()) return placer_gt.status();
  auto viewer_gt = common::ReadTumTrajectory(viewer_groundtruth);
  if (!viewer_gt.ok()) return viewer_gt.status();
  if (keyframes->empty()) return common::Status::Error(placement.own_keyframes + ": no keyframes");

  // The placing keyframe: the first one `time_s` after the first keyframe (as the enode's
  // script runner picks it).
  std::vector<double> times;
  for (const auto& k : *keyframes) times.push_back(k.timestamp_s);
  std::sort(times.begin(), times.end());
  double kf_time = -1;
  for (double t : times)
    if (t - times.front() + 1e-9 >= placement.time_s) {
      kf_time = t;
      break;
    }
  if (kf_time < 0) return common::Status::Error("no keyframe " + std::to_string(placement.time_s) + " s in");

  // Ground truth of the anchor: the pixel's ray against the rendered surface.
  SceneOptions scene_options;
  scene_options.seed = seed;
  auto scene = BuildScene(scene_options);
  if (!scene.ok()) return scene.status();
  const common::PinholeCamera camera = DefaultCamera(640, 480);
  Rasteriser rasteriser(&scene.value(), camera);
  auto world_from_kf = PoseAt(*placer_gt, kf_time);
  if (!world_from_kf.ok()) return world_from_kf.status();
  const RenderedFrame frame = rasteriser.Render(*world_from_kf);
  const int u = static_cast<int>(std::lround(placement.u)), v = static_cast<int>(std::lround(placement.v));
  if (u < 0 || v < 0 || u >= frame.depth_m.cols || v >= frame.depth_m.rows)
    return common::Status::Error("placement pixel outside the image");
  const double z = frame.depth_m.at<float>(v, u);
  if (!(z > 0)) return common::Status::Error("no surface under the placement pixel");
  const Eigen::Vector3d anchor_world =
      *world_from_kf * (camera.Unproject(Eigen::Vector2d(placement.u, placement.v)) * z);

  std::ifstream csv(objects_csv);
  if (!csv) return common::Status::Error("cannot read " + objects_csv);
  std::string line;
  std::getline(csv, line);  // header
  ArPixelScore score;
  while (std::getline(csv, line)) {
    std::stringstream ss(line);
    std::string f[6];
    for (auto& x : f) std::getline(ss, x, ',');
    if (f[5].empty()) continue;
    if (static_cast<uint32_t>(std::stoul(f[3])) != placement.owner) continue;
    auto world_from_cam = PoseAt(*viewer_gt, std::stod(f[1]));
    if (!world_from_cam.ok()) continue;
    const Eigen::Vector3d p = world_from_cam->Inverse() * anchor_world;
    if (p.z() <= 0) continue;
    const Eigen::Vector2d expected = camera.Project(p);
    score.errors_px.push_back((expected - Eigen::Vector2d(std::stod(f[4]), std::stod(f[5]))).norm());
  }
  score.frames = static_cast<int>(score.errors_px.size());
  if (score.frames == 0) return common::Status::Error(objects_csv + " never draws node " +
                                                      std::to_string(placement.owner) + "'s object");
  score.median_px = Quantile(score.errors_px, 0.5);
  score.p90_px = Quantile(score.errors_px, 0.9);
  score.max_px = Quantile(score.errors_px, 1.0);
  return score;
}

}  // namespace dslam::tools
