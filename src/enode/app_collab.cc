#include "enode/app_collab.h"

#include <algorithm>
#include <map>

#include "common/core/logging.h"
#include "common/core/percentile.h"
#include "common/io/trajectory_io.h"
#include "enode/ar/ar_output.h"
#include "enode/pipeline/outputs.h"

namespace dslam::enode {

void SummariseCollab(const CollabHub& hub, double elapsed_s, RunSummary* summary) {
  const CollabStats link = hub.link_stats();
  summary->keyframe_bytes_median = common::Percentile(link.keyframe_bytes, 0.5);
  summary->keyframe_bytes_p95 = common::Percentile(link.keyframe_bytes, 0.95);
  summary->peer_keyframe_bytes_median = common::Percentile(link.peer_keyframe_bytes, 0.5);
  summary->bytes_per_s = elapsed_s > 0 ? (link.bytes_to_mnode + link.bytes_to_peers) / elapsed_s : 0.0;
  summary->bytes_to_mnode = static_cast<double>(link.bytes_to_mnode);
  summary->bytes_to_peers = static_cast<double>(link.bytes_to_peers);
  summary->merges = hub.merges();
  for (const JoinedKeyframePose& p : hub.PeerKeyframePoses()) summary->peer_keyframes += p.received;
  summary->inter_map_edges = hub.inter_map_edges();
  for (const CollabHub::MergeMoved& m : hub.MergeMovements()) {
    summary->merge_moved = std::max(summary->merge_moved, m.translation);
    summary->merge_moved_deg = std::max(summary->merge_moved_deg, m.rotation_deg);
  }
}

common::Status WriteMergedKeyframes(const RunSnapshot& snapshot, const CollabHub& hub,
                                    const std::string& out_dir) {
  common::Trajectory own = KeyframeTrajectory(snapshot);
  DSLAM_RETURN_IF_ERROR(common::WriteTumTrajectory(own, out_dir + "/own_keyframes.tum"));
  common::Trajectory peers;
  for (const JoinedKeyframePose& p : hub.PeerKeyframePoses())
    if (p.received) peers.push_back({p.timestamp_s, p.map_from_kf.ToRigid()});  // time known
  const auto by_time = [](const common::StampedPose& a, const common::StampedPose& b) {
    return a.timestamp_s < b.timestamp_s;
  };
  std::sort(peers.begin(), peers.end(), by_time);
  DSLAM_RETURN_IF_ERROR(common::WriteTumTrajectory(peers, out_dir + "/peer_keyframes.tum"));
  common::Trajectory merged = own;
  merged.insert(merged.end(), peers.begin(), peers.end());
  std::sort(merged.begin(), merged.end(), by_time);
  return common::WriteTumTrajectory(merged, out_dir + "/keyframes.tum");
}

namespace {

std::optional<common::Sim3d> AnchorPose(const RunSnapshot& snapshot, const CollabHub& hub,
                                        common::KeyframeId id) {
  if (auto it = snapshot.world_from_kf.find(id); it != snapshot.world_from_kf.end()) return it->second;
  for (const auto& p : hub.PeerKeyframePoses())
    if (p.id == id) return p.map_from_kf;
  return std::nullopt;
}

}  // namespace

common::Status WriteArFrames(const RunSnapshot& snapshot, const CollabHub& hub,
                             const common::SequenceOptions& sequence,
                             const common::PinholeCamera& input_camera, const std::string& ar_dir) {
  auto reader = common::OpenSequence(sequence);
  if (!reader.ok()) return reader.status();
  const common::PinholeCamera camera = input_camera.Undistorted();
  const common::UndistortMaps maps = common::MakeUndistortMaps(input_camera);
  ArOutput out;
  DSLAM_RETURN_IF_ERROR(out.Open(ar_dir, camera));

  std::vector<PlacedObject> objects;
  for (const auto& o : hub.Objects()) {
    auto anchor = AnchorPose(snapshot, hub, o.anchor);
    if (!anchor) continue;
    objects.push_back({o, *anchor * o.anchor_from_object});
  }
  const std::map<int, common::Sim3d> frame_poses = FramePoses(snapshot);
  std::map<int, const FrameRecord*> by_index;
  for (const auto& f : snapshot.frames) by_index[f.index] = &f;
  std::map<common::KeyframeId, std::shared_ptr<const common::Keyframe>> keyframes;
  for (const auto& kf : snapshot.keyframes) keyframes[kf->id] = kf;

  while (true) {
    auto frame = (*reader)->Next();
    if (!frame.ok()) return frame.status();
    if (!frame->has_value()) break;
    auto rec = by_index.find((*frame)->index);
    if (rec == by_index.end()) continue;  // not tracked (before initialisation)
    const FrameRecord& f = *rec->second;
    auto kf_pose = snapshot.world_from_kf.find(f.kf);
    if (kf_pose == snapshot.world_from_kf.end()) continue;
    ArFrame ar;
    ar.index = f.index;
    ar.timestamp_s = f.timestamp_s;
    ar.grey = common::Undistort((*frame)->image, maps);
    const auto map_from_cam = frame_poses.find(f.index);
    if (map_from_cam == frame_poses.end()) continue;
    ar.cam_from_map = map_from_cam->second.Inverse();
    // The keyframe's semi-dense points (every 4th), in the map.
    if (auto kf = keyframes.find(f.kf); kf != keyframes.end()) {
      const cv::Mat& d = kf->second->inv_depth;
      for (int y = 0; y < d.rows; y += 2)
        for (int x = (y / 2) % 2; x < d.cols; x += 2) {
          const float id = d.at<float>(y, x);
          if (id > 0)
            ar.points_in_map.push_back(kf_pose->second * (kf->second->camera.Unproject({x, y}) / id));
        }
    }
    DSLAM_RETURN_IF_ERROR(out.Write(ar, objects));
  }
  DSLAM_LOG(INFO, "ar") << out.frames_written() << " AR frames with " << objects.size()
                        << " objects in " << ar_dir;
  return common::Status::Ok();
}

}  // namespace dslam::enode
