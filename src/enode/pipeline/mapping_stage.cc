#include "enode/pipeline/mapping_stage.h"

#include <cmath>

#include "common/core/logging.h"

namespace dslam::enode {

using common::Rigid3d;
using common::Sim3d;

void MappingStage::Run() {
  while (std::optional<MappingRequest> req = in_->Pop()) {
    if (const auto* init = std::get_if<InitRequest>(&*req)) {
      HandleInit(*init);
    } else if (const auto* reloc = std::get_if<RelocaliseRequest>(&*req)) {
      HandleRelocalise(*reloc);
    } else {
      HandleTracked(std::get<TrackedFrame>(*req));
    }
  }
  if (current_) FinishCurrent();
  out_->Close();
}

void MappingStage::HandleInit(const InitRequest& req) {
  if (req.new_submap) {
    // The lost map ends with its current keyframe; the new one has its own ids and frame.
    if (current_) FinishCurrent();
    map_id_ = common::SubmapId(options_.node_id, next_submap_++);
    next_local_id_ = 0;
    DSLAM_LOG(INFO, "mapping") << "sub-map " << common::MapName(map_id_) << " begins";
  }
  ActiveKeyframe kf;
  kf.id = NextId();
  kf.frame = req.keyframe;
  // Scale so that the seeds' median inverse depth is 1 before searching the lines.
  std::vector<float> ds;
  for (const DepthSeed& s : req.seeds) ds.push_back(s.inv_depth);
  float median = 1.f;
  if (!ds.empty()) {
    std::nth_element(ds.begin(), ds.begin() + ds.size() / 2, ds.end());
    median = ds[ds.size() / 2];
  }
  const float seed_scale = 1.f / median;  // inverse depths multiply by this
  Rigid3d second_from_kf = req.second_from_kf;
  second_from_kf.translation /= seed_scale;
  const int w = camera_.width, h = camera_.height;
  ObserveStats st;
  DirectTracker tracker(options_.init_tracker);
  for (int round = 0; round <= options_.init_refinements; ++round) {
    kf.depth = std::make_unique<DepthMap>(camera_, req.keyframe->pyramid, options_.depth);
    for (const DepthSeed& s : req.seeds) {
      const int x = static_cast<int>(std::lround(s.px.x())), y = static_cast<int>(std::lround(s.px.y()));
      if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) continue;
      const float d = s.inv_depth * seed_scale;
      const float sd = options_.seed_relative_sigma * d;
      kf.depth->SetHypothesis(x, y, d, sd * sd, options_.depth.validity_initial);
    }
    st = kf.depth->Observe(*req.second->pyramid, second_from_kf, 1.f, 0.f, /*create=*/true);
    kf.depth->Regularise();
    if (round == options_.init_refinements) break;
    // Refine the two-view pose by direct alignment against the new depth (keeping the
    // baseline length, which fixes the scale), then search again.
    std::vector<float> d, v;
    kf.depth->Export(&d, &v);
    const TrackingReferencePtr ref = BuildTrackingReference(
        kf.id, Sim3d(), camera_, *req.keyframe->pyramid, d, v, options_.tracking_max_points);
    const TrackResult r = tracker.Track(*ref, *req.second->pyramid, second_from_kf, 1.f, 0.f);
    if (r.lost) break;
    const double len = second_from_kf.translation.norm();
    second_from_kf = r.frame_from_kf;
    second_from_kf.translation *= len / std::max(1e-12, second_from_kf.translation.norm());
  }
  DSLAM_VLOG(1, "mapping") << "refined second_from_kf t = "
                           << second_from_kf.translation.normalized().transpose()
                           << " w = " << second_from_kf.Log().tail<3>().transpose();
  // Re-normalise the mean inverse depth to 1.
  const float mean = kf.depth->MeanInvDepth();
  kf.depth->ScaleInvDepth(1.f / mean);
  second_from_kf.translation *= mean;
  DSLAM_LOG(INFO, "mapping") << "first keyframe " << kf.id.ToString() << ": "
                             << kf.depth->NumValid() << " depth pixels (" << st.created
                             << " from stereo, " << req.seeds.size() << " seeds)";
  current_ = std::move(kf);
  Publish(second_from_kf);
}

void MappingStage::HandleTracked(const TrackedFrame& tf) {
  if (!current_ || tf.kf != current_->id) {
    Publish(std::nullopt);  // stale frame (asynchronous mode): just answer
    return;
  }
  current_->depth->Observe(*tf.frame->pyramid, tf.frame_from_kf, tf.affine_a, tf.affine_b,
                           /*create=*/true);
  current_->depth->Regularise();
  if (!tf.make_keyframe) {
    Publish(std::nullopt);
    return;
  }
  // New keyframe at the tracked frame.
  ActiveKeyframe next = StartKeyframe(*current_->depth, current_->id, current_->world_from_kf,
                                      tf.frame, tf.frame_from_kf, tf.information);
  DSLAM_VLOG(1, "mapping") << "keyframe " << next.id.ToString() << " at frame "
                           << tf.frame->index << ", " << next.depth->NumValid()
                           << " propagated depth pixels";
  FinishCurrent();
  current_ = std::move(next);
  Publish(std::nullopt);
}

MappingStage::ActiveKeyframe MappingStage::StartKeyframe(
    const DepthMap& depth, common::KeyframeId from, const Sim3d& world_from_from,
    const FramePtr& frame, const Rigid3d& frame_from_kf,
    const Eigen::Matrix<double, 6, 6>& information) {
  // Propagate the depth, normalise the scale: x_frame = f * x_new with f = 1 / mean (depths
  // grow by the factor mean).
  std::unique_ptr<DepthMap> next_depth = depth.Propagate(frame_from_kf, frame->pyramid);
  const float mean = next_depth->MeanInvDepth();
  next_depth->ScaleInvDepth(1.f / mean);
  const Sim3d frame_from_new(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 1.0 / mean);
  const Sim3d old_from_new = Sim3d(frame_from_kf.Inverse()) * frame_from_new;
  ActiveKeyframe next;
  next.id = NextId();
  next.frame = frame;
  next.world_from_kf = world_from_from * old_from_new;
  next.depth = std::move(next_depth);
  common::PoseGraphEdge edge;
  edge.from = from;
  edge.to = next.id;
  edge.from_from_to = old_from_new;
  edge.information.setZero();
  edge.information.topLeftCorner<6, 6>() = information;
  edge.information(6, 6) = options_.edge_scale_information;
  next.edge_from_previous = edge;
  return next;
}

void MappingStage::HandleRelocalise(const RelocaliseRequest& req) {
  const common::Keyframe& old = *req.keyframe;
  const int w = camera_.width, h = camera_.height;
  if (old.inv_depth.rows != h || old.inv_depth.cols != w || old.variance.size() != old.inv_depth.size() ||
      old.image.size() != old.inv_depth.size()) {
    Publish(std::nullopt, false);
    return;
  }
  // The old keyframe's depth as a filter state again (its pyramid rebuilt from the image).
  auto pyramid = std::make_shared<common::ImagePyramid>(old.image, req.frame->pyramid->num_levels());
  auto depth = std::make_unique<DepthMap>(camera_, pyramid, options_.depth);
  for (int y = 1; y < h - 1; ++y) {
    const float* d = old.inv_depth.ptr<float>(y);
    const float* v = old.variance.ptr<float>(y);
    for (int x = 1; x < w - 1; ++x)
      if (d[x] > 0.f && v[x] > 0.f) depth->SetHypothesis(x, y, d[x], v[x], options_.depth.validity_max);
  }
  std::vector<float> d, v;
  depth->Export(&d, &v);
  const TrackingReferencePtr ref = BuildTrackingReference(
      old.id, old.map_from_kf, camera_, *pyramid, d, v, options_.tracking_max_points);
  DirectTracker tracker(options_.init_tracker);
  const TrackResult r = tracker.Track(*ref, *req.frame->pyramid, req.frame_from_kf, 1.f, 0.f);
  const double correction = (r.frame_from_kf.Inverse().translation -
                             req.frame_from_kf.Inverse().translation).norm();
  if (r.lost || correction > options_.relocalisation_max_correction) {
    DSLAM_LOG(INFO, "mapping") << "relocalisation of frame " << req.frame->index << " against "
                               << old.id.ToString() << " rejected: "
                               << (r.lost ? "direct alignment lost"
                                          : "direct alignment moved the camera by " +
                                                std::to_string(correction));
    Publish(std::nullopt, false);
    return;
  }
  if (current_) FinishCurrent();
  // A new keyframe at the frame, as if it had been made while tracking the old keyframe.
  ActiveKeyframe next =
      StartKeyframe(*depth, old.id, old.map_from_kf, req.frame, r.frame_from_kf, r.information);
  DSLAM_LOG(INFO, "mapping") << "relocalised frame " << req.frame->index << " against "
                             << old.id.ToString() << ": new keyframe " << next.id.ToString()
                             << ", " << next.depth->NumValid() << " depth pixels";
  current_ = std::move(next);
  Publish(std::nullopt, true);
}

void MappingStage::Publish(std::optional<Rigid3d> second_from_kf, std::optional<bool> relocalised) {
  if (!current_ && !relocalised) return;  // an answer to a relocalisation is always sent
  MappingUpdate up;
  if (current_) {
    std::vector<float> d, v;
    current_->depth->Export(&d, &v);
    up.reference = BuildTrackingReference(current_->id, current_->world_from_kf, camera_,
                                          *current_->frame->pyramid, d, v,
                                          options_.tracking_max_points);
  }
  up.second_from_kf = second_from_kf;
  up.relocalised = relocalised;
  // The update channel is a mailbox: only the newest snapshot matters.
  while (!updates_->TryPush(up)) {
    if (updates_->closed()) return;
    updates_->TryPop();
  }
}

void MappingStage::FinishCurrent() {
  current_->depth->Regularise();
  auto kf = std::make_shared<common::Keyframe>();
  kf->id = current_->id;
  kf->timestamp_s = current_->frame->timestamp_s;
  kf->map_from_kf = current_->world_from_kf;
  kf->camera = camera_;
  kf->image = current_->frame->image;
  std::vector<float> d, v;
  current_->depth->Export(&d, &v);
  kf->inv_depth = cv::Mat(camera_.height, camera_.width, CV_32FC1);
  kf->variance = cv::Mat(camera_.height, camera_.width, CV_32FC1);
  std::copy(d.begin(), d.end(), kf->inv_depth.ptr<float>());
  std::copy(v.begin(), v.end(), kf->variance.ptr<float>());
  FinishedKeyframe fk;
  fk.keyframe = std::move(kf);
  fk.edge_from_previous = current_->edge_from_previous;
  out_->Push(std::move(fk));
  current_.reset();
}

}  // namespace dslam::enode
