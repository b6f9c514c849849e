#include "enode/pipeline/outputs.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "common/core/json.h"
#include "common/core/percentile.h"
#include "common/io/ply_io.h"

namespace dslam::enode {

namespace {
common::Rigid3d ToRigid(const common::Sim3d& s) { return common::Rigid3d(s.rotation, s.translation); }
}  // namespace

namespace {
// The part of the map a keyframe's pose is in: 0 = the node's first map (and what joined
// it), else the map id of a sub-map not joined yet.
uint32_t PartOf(const RunSnapshot& snapshot, common::KeyframeId id) {
  const auto it = snapshot.detached.find(id);
  return it == snapshot.detached.end() ? 0 : it->second;
}
}  // namespace

std::map<int, common::Sim3d> FramePoses(const RunSnapshot& snapshot, uint32_t part) {
  std::map<common::KeyframeId, double> kf_time;
  std::map<double, common::KeyframeId> kf_at;
  for (const auto& kf : snapshot.keyframes)
    if (snapshot.world_from_kf.count(kf->id) && PartOf(snapshot, kf->id) == part) {
      kf_time[kf->id] = kf->timestamp_s;
      kf_at.emplace(kf->timestamp_s, kf->id);
    }
  // Each keyframe A whose successor B was made from a frame b tracked against A: the
  // correction, in A's frame, that takes b's tracked pose onto B's optimised one.
  struct Segment {
    double t_from = 0.0, t_to = 0.0;
    common::Rigid3d correction;
  };
  std::map<common::KeyframeId, Segment> segments;
  for (const FrameRecord& f : snapshot.frames) {
    const auto b = kf_at.find(f.timestamp_s);
    if (b == kf_at.end() || b->second == f.kf || segments.count(f.kf) || !kf_time.count(f.kf)) continue;
    const common::Sim3d& world_from_a = snapshot.world_from_kf.at(f.kf);
    const common::Rigid3d tracked = ToRigid(world_from_a * common::Sim3d(f.frame_from_kf.Inverse()));
    const common::Rigid3d a = ToRigid(world_from_a);
    const common::Rigid3d optimised = ToRigid(snapshot.world_from_kf.at(b->second));
    segments[f.kf] = {kf_time[f.kf], f.timestamp_s, a.Inverse() * optimised * tracked.Inverse() * a};
  }
  std::map<int, common::Sim3d> poses;
  for (const FrameRecord& f : snapshot.frames) {
    if (!kf_time.count(f.kf)) continue;
    const common::Sim3d& world_from_kf = snapshot.world_from_kf.at(f.kf);
    common::Sim3d world_from_cam = world_from_kf * common::Sim3d(f.frame_from_kf.Inverse());
    if (const auto s = segments.find(f.kf); s != segments.end() && s->second.t_to > s->second.t_from) {
      const Segment& seg = s->second;
      const double alpha = std::clamp((f.timestamp_s - seg.t_from) / (seg.t_to - seg.t_from), 0.0, 1.0);
      const common::Rigid3d a = ToRigid(world_from_kf);
      const common::Rigid3d c = a * common::Rigid3d::Exp(alpha * seg.correction.Log()) * a.Inverse();
      world_from_cam = common::Sim3d(c) * world_from_cam;
    }
    poses[f.index] = world_from_cam;
  }
  return poses;
}

common::Trajectory FrameTrajectory(const RunSnapshot& snapshot, uint32_t part) {
  common::Trajectory traj;
  const std::map<int, common::Sim3d> poses = FramePoses(snapshot, part);
  std::set<int> written;
  for (const FrameRecord& f : snapshot.frames)
    if (const auto p = poses.find(f.index); p != poses.end() && written.insert(f.index).second)
      traj.push_back({f.timestamp_s, ToRigid(p->second)});
  std::sort(traj.begin(), traj.end(),
            [](const common::StampedPose& a, const common::StampedPose& b) {
              return a.timestamp_s < b.timestamp_s;
            });
  return traj;
}

common::Trajectory KeyframeTrajectory(const RunSnapshot& snapshot, uint32_t part) {
  common::Trajectory traj;
  for (const auto& kf : snapshot.keyframes) {
    if (PartOf(snapshot, kf->id) != part) continue;
    auto it = snapshot.world_from_kf.find(kf->id);
    traj.push_back({kf->timestamp_s, ToRigid(it != snapshot.world_from_kf.end() ? it->second
                                                                                : kf->map_from_kf)});
  }
  std::sort(traj.begin(), traj.end(),
            [](const common::StampedPose& a, const common::StampedPose& b) {
              return a.timestamp_s < b.timestamp_s;
            });
  return traj;
}

common::Status CheckOutputDir(const std::string& dir, const std::string& what) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return common::Status::Error(what + " " + dir + ": cannot create the folder: " + ec.message());
  const std::string probe = dir + "/.dslam-write-test";
  {
    std::ofstream out(probe);
    out << "dslam\n";
    out.close();
    if (!out) {
      std::filesystem::remove(probe, ec);
      return common::Status::Error(what + " " + dir + ": cannot write in the folder");
    }
  }
  std::filesystem::remove(probe, ec);
  return common::Status::Ok();
}

common::Status WriteRunOutputs(const RunSnapshot& snapshot, const RunSummary& summary,
                               const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return common::Status::Error("cannot create output directory " + out_dir + ": " + ec.message());
  const common::Trajectory frames = FrameTrajectory(snapshot);
  DSLAM_RETURN_IF_ERROR(common::WriteTumTrajectory(frames, out_dir + "/frames.tum"));
  DSLAM_RETURN_IF_ERROR(
      common::WriteTumTrajectory(KeyframeTrajectory(snapshot), out_dir + "/keyframes.tum"));
  // Sub-maps not joined to the first map have their own frame: their own files.
  std::set<uint32_t> detached_parts;
  for (const auto& [id, part] : snapshot.detached) detached_parts.insert(part);
  for (uint32_t part : detached_parts) {
    const std::string base = out_dir + "/submap_" + common::MapName(part);
    DSLAM_RETURN_IF_ERROR(common::WriteTumTrajectory(FrameTrajectory(snapshot, part), base + "_frames.tum"));
    DSLAM_RETURN_IF_ERROR(
        common::WriteTumTrajectory(KeyframeTrajectory(snapshot, part), base + "_keyframes.tum"));
  }

  // Semi-dense points of every keyframe with a fairly certain depth, in the world.
  std::vector<common::ColoredPoint> points;
  for (const auto& kf : snapshot.keyframes) {
    if (PartOf(snapshot, kf->id) != 0) continue;
    auto it = snapshot.world_from_kf.find(kf->id);
    const common::Sim3d world_from_kf = it != snapshot.world_from_kf.end() ? it->second : kf->map_from_kf;
    for (int y = 0; y < kf->inv_depth.rows; ++y)
      for (int x = 0; x < kf->inv_depth.cols; ++x) {
        const float d = kf->inv_depth.at<float>(y, x), v = kf->variance.at<float>(y, x);
        if (!(d > 0.f) || std::sqrt(v) > 0.1f * d) continue;
        const Eigen::Vector3d p = kf->camera.Unproject({x, y}) / d;
        common::ColoredPoint cp;
        cp.position = (world_from_kf * p).cast<float>();
        const uint8_t g = kf->image.at<uint8_t>(y, x);
        cp.r = cp.g = cp.b = g;
        points.push_back(cp);
      }
  }
  DSLAM_RETURN_IF_ERROR(common::WritePly(points, out_dir + "/map.ply"));

  if (summary.write_keyframes) {
    std::filesystem::create_directories(out_dir + "/keyframes", ec);
    for (const auto& kf : snapshot.keyframes) {
      char name[32];
      if (common::SubmapIndex(kf->id.node) == 0)
        std::snprintf(name, sizeof(name), "/keyframes/%06u", kf->id.local);
      else
        std::snprintf(name, sizeof(name), "/keyframes/s%u_%06u", common::SubmapIndex(kf->id.node), kf->id.local);
      const std::string base = out_dir + name;
      if (!cv::imwrite(base + "_image.png", kf->image) ||
          !cv::imwrite(base + "_inv_depth.tiff", kf->inv_depth) ||
          !cv::imwrite(base + "_variance.tiff", kf->variance))
        return common::Status::Error("cannot write " + base + "_*");
    }
  }
  std::ofstream js(out_dir + "/stats.json");
  if (!js) return common::Status::Error("cannot write " + out_dir + "/stats.json");
  js << std::setprecision(6) << "{\n"
     << "  \"frames\": " << frames.size() << ",\n"
     << "  \"frames_in\": " << snapshot.frames_in << ",\n"
     << "  \"keyframes\": " << snapshot.keyframes.size() << ",\n"
     << "  \"map_points\": " << points.size() << ",\n"
     << "  \"tracking_median_ms\": " << common::Percentile(snapshot.tracking_ms, 0.5) << ",\n"
     << "  \"tracking_p95_ms\": " << common::Percentile(snapshot.tracking_ms, 0.95) << ",\n"
     << "  \"tracking_lost\": " << snapshot.tracking_lost << ",\n"
     << "  \"relocalisations\": " << snapshot.relocalisations << ",\n"
     << "  \"relocalise_waits_timed_out\": " << snapshot.relocalise_waits_timed_out << ",\n"
     << "  \"hypothesis_frames\": " << snapshot.hypothesis_frames << ",\n"
     << "  \"submaps\": " << snapshot.submaps << ",\n"
     << "  \"submap_joins\": " << snapshot.submap_joins << ",\n"
     << "  \"detached_keyframes\": " << snapshot.detached.size() << ",\n"
     << "  \"loaded_keyframes\": " << summary.loaded_keyframes << ",\n"
     << "  \"constraints\": " << summary.constraints << ",\n"
     << "  \"loop_closures\": " << summary.loop_closures << ",\n"
     << "  \"initialised\": " << (snapshot.initialised ? "true" : "false") << ",\n"
     << "  \"init_message\": \"" << common::JsonEscape(snapshot.init_message) << "\",\n"
     << "  \"last_submap_initialised\": " << (snapshot.submap_not_initialised.empty() ? "true" : "false") << ",\n"
     << "  \"last_submap_message\": \"" << common::JsonEscape(snapshot.submap_not_initialised) << "\",\n"
     << "  \"lens_k1\": " << summary.lens_k1 << ",\n"
     << "  \"lens_applied\": " << (summary.lens_applied ? "true" : "false") << ",\n"
     << "  \"lens_message\": \"" << common::JsonEscape(summary.lens_message) << "\",\n"
     << "  \"lens_calibration_s\": " << summary.lens_calibration_s << ",\n"
     << "  \"vignette_corner_falloff\": " << 1.0 - std::exp(snapshot.vignette_corner_log) << ",\n"
     << "  \"vignette_applied\": " << (snapshot.vignette_applied ? "true" : "false") << ",\n"
     << "  \"frames_delivered\": " << summary.frames_delivered << ",\n"
     << "  \"dropped_frames\": " << summary.dropped_frames << ",\n"
     << "  \"camera_missed\": " << summary.camera_missed << ",\n"
     << "  \"recorded_frames\": " << summary.recorded_frames << ",\n"
     << "  \"unrecorded_frames\": " << summary.unrecorded_frames << ",\n"
     << "  \"input_end\": \"" << common::JsonEscape(summary.input_end) << "\",\n"
     << "  \"deterministic\": " << (summary.deterministic ? "true" : "false") << ",\n"
     << "  \"keyframe_bytes_median\": " << summary.keyframe_bytes_median << ",\n"
     << "  \"keyframe_bytes_p95\": " << summary.keyframe_bytes_p95 << ",\n"
     << "  \"peer_keyframe_bytes_median\": " << summary.peer_keyframe_bytes_median << ",\n"
     << "  \"bytes_per_s\": " << summary.bytes_per_s << ",\n"
     << "  \"bytes_to_mnode\": " << summary.bytes_to_mnode << ",\n"
     << "  \"bytes_to_peers\": " << summary.bytes_to_peers << ",\n"
     << "  \"merges\": " << summary.merges << ",\n"
     << "  \"peer_keyframes\": " << summary.peer_keyframes << ",\n"
     << "  \"inter_map_edges\": " << summary.inter_map_edges << ",\n"
     << "  \"merge_moved\": " << summary.merge_moved << ",\n"
     << "  \"merge_moved_deg\": " << summary.merge_moved_deg << ",\n"
     << "  \"elapsed_s\": " << summary.elapsed_s << "\n"
     << "}\n";
  if (!js) return common::Status::Error("cannot write " + out_dir + "/stats.json");
  return common::Status::Ok();
}

}  // namespace dslam::enode
