#include "enode/pipeline/mapping_stage.h"

#include <cmath>

#include "common/core/logging.h"
#include "enode/window/depth_change.h"

namespace dslam::enode {

using common::Rigid3d;
using common::Sim3d;

void MappingStage::Run() {
  std::deque<MappingRequest> queued;
  uint64_t skipped_frames = 0;  // asynchronous mode: frames superseded before mapping
  while (true) {
    if (queued.empty()) {
      std::optional<MappingRequest> req = in_->Pop();
      if (!req) break;
      queued.push_back(std::move(*req));
    }
    if (!options_.deterministic)
      while (std::optional<MappingRequest> more = in_->TryPop()) queued.push_back(std::move(*more));
    MappingRequest req = std::move(queued.front());
    queued.pop_front();
    if (!options_.deterministic && Superseded(req, queued)) {
      ++skipped_frames;
      continue;
    }
    if (const auto* init = std::get_if<InitRequest>(&req)) {
      HandleInit(*init);
    } else if (const auto* reloc = std::get_if<RelocaliseRequest>(&req)) {
      HandleRelocalise(*reloc);
    } else {
      HandleTracked(std::get<TrackedFrame>(req));
    }
  }
  if (skipped_frames > 0)
    DSLAM_LOG(INFO, "mapping") << skipped_frames
                               << " tracked frames skipped while mapping was behind";
  // The stream's last frames were tracked against the current keyframe and never took part
  // in a window solve: one more with the last of them refines the newest keyframes.
  if (current_ && last_tracked_ && last_tracked_->kf == current_->id) {
    double log_a = 0.0, b = 0.0;
    std::optional<Eigen::Matrix<double, 6, 6>> information;
    RefineWindow(*last_tracked_, &log_a, &b, &information);
  }
  last_tracked_.reset();
  if (current_) FinishCurrent();
  EmitWindow(0, true);
  out_->Close();
}

bool MappingStage::Superseded(const MappingRequest& req,
                              const std::deque<MappingRequest>& queued) const {
  const auto* tf = std::get_if<TrackedFrame>(&req);
  // Only by the next request, so that the order around an initialisation or a
  // relocalisation stays.
  return tf && !tf->make_keyframe && !queued.empty() &&
         std::holds_alternative<TrackedFrame>(queued.front());
}

void MappingStage::HandleInit(const InitRequest& req) {
  if (req.new_submap) {
    // The lost map ends with its current keyframe; the new one has its own ids and frame.
    if (current_) FinishCurrent();
    EmitWindow(0, true);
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
        kf.id, Sim3d(), camera_, *req.keyframe->pyramid, std::move(d), v, options_.tracking_max_points);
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
  const Rigid3d observed_from_kf =
      options_.oracle ? options_.oracle->Apply(tf.frame->timestamp_s, current_->frame->timestamp_s,
                                               tf.frame_from_kf)
                      : tf.frame_from_kf;
  current_->depth->Observe(*tf.frame->pyramid, observed_from_kf, tf.affine_a, tf.affine_b,
                           /*create=*/true, tf.vignette.get());
  const bool young = ++current_->frames_observed <= options_.refresh_young_frames;
  const bool refresh = tf.make_keyframe || young ||
                       ++frames_since_refresh_ >= std::max(1, options_.refresh_every);
  if (refresh) {
    current_->depth->Regularise();
    frames_since_refresh_ = 0;
  }
  if (!tf.make_keyframe) {
    last_tracked_ = tf;
    Publish(std::nullopt, std::nullopt, refresh);
    return;
  }
  // New keyframe at the tracked frame, its pose refined in the window first.
  double log_a = 0.0, b = 0.0;
  std::optional<Eigen::Matrix<double, 6, 6>> window_information;
  const Rigid3d frame_from_kf = RefineWindow(tf, &log_a, &b, &window_information);
  ActiveKeyframe next = StartKeyframe(*current_->depth, current_->id, current_->world_from_kf,
                                      tf.frame, frame_from_kf,
                                      window_information ? *window_information : tf.information);
  next.log_a = log_a;
  next.b = b;
  DSLAM_VLOG(1, "mapping") << "keyframe " << next.id.ToString() << " at frame "
                           << tf.frame->index << ", " << next.depth->NumValid()
                           << " propagated depth pixels";
  FinishCurrent();
  current_ = std::move(next);
  last_tracked_.reset();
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
      old.id, old.map_from_kf, camera_, *pyramid, std::move(d), v, options_.tracking_max_points);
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
  EmitWindow(0, true);  // the window's chain ends here
  // A new keyframe at the frame, as if it had been made while tracking the old keyframe.
  ActiveKeyframe next =
      StartKeyframe(*depth, old.id, old.map_from_kf, req.frame, r.frame_from_kf, r.information);
  DSLAM_LOG(INFO, "mapping") << "relocalised frame " << req.frame->index << " against "
                             << old.id.ToString() << ": new keyframe " << next.id.ToString()
                             << ", " << next.depth->NumValid() << " depth pixels";
  current_ = std::move(next);
  Publish(std::nullopt, true);
}

void MappingStage::Publish(std::optional<Rigid3d> second_from_kf, std::optional<bool> relocalised,
                           bool with_reference) {
  if (!current_ && !relocalised) return;  // an answer to a relocalisation is always sent
  if (!with_reference && !options_.deterministic) return;
  MappingUpdate up;
  if (current_ && with_reference) {
    std::vector<float> d, v;
    current_->depth->Export(&d, &v);
    up.reference = BuildTrackingReference(current_->id, current_->world_from_kf, camera_,
                                          *current_->frame->pyramid, std::move(d), v,
                                          options_.tracking_max_points,
                                          current_->frame->timestamp_s);
  }
  up.second_from_kf = second_from_kf;
  up.relocalised = relocalised;
  up.keyframes_handed_on = handed_on_;
  // Deterministic mode: tracking takes every answer, in order. Otherwise the update
  // channel is a mailbox: only the newest snapshot matters.
  if (options_.deterministic) {
    updates_->Push(std::move(up));
    return;
  }
  while (!updates_->TryPush(up)) {
    if (updates_->closed()) return;
    updates_->TryPop();
  }
}

namespace {

std::vector<float> MatToVector(const cv::Mat& m) {
  std::vector<float> v(m.total());
  for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<float>(y), m.cols, v.data() + static_cast<size_t>(y) * m.cols);
  return v;
}

// A refined point replaces the filter's value only when the solve knows it better than the
// filter did: with a loose prior (window.prior_variance_scale) a point the frames hardly
// constrain (a pan) would otherwise come back with the solve's noise (the filter's value
// and variance stay; the field still scales it).
bool WriteBack(const WindowPoint& p) { return p.refined_variance <= p.variance; }

WindowKeyframe MakeWindowKeyframe(std::shared_ptr<const common::ImagePyramid> pyramid,
                                  const Sim3d& world_from_kf, double log_a, double b) {
  WindowKeyframe w;
  w.pyramid = std::move(pyramid);
  w.world_from_kf = Rigid3d(world_from_kf.rotation, world_from_kf.translation);
  w.scale = world_from_kf.scale;
  w.log_a = log_a;
  w.b = b;
  return w;
}

}  // namespace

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
  WindowEntry entry{std::move(kf), current_->frame->pyramid, current_->edge_from_previous,
                    current_->log_a, current_->b};
  current_.reset();
  window_.push_back(std::move(entry));
  EmitWindow(options_.window_keyframes > 1 ? static_cast<size_t>(options_.window_pending) : 0);
}

void MappingStage::EmitWindow(size_t keep, bool chain_ends) {
  const int max_anchors = options_.WindowAnchors();
  while (window_.size() > keep) {
    WindowEntry& e = window_.front();
    FinishedKeyframe fk;
    fk.window_related.assign(window_related_.begin(), window_related_.end());
    if (max_anchors > 0 && !chain_ends) {
      window_related_.push_back(e.keyframe->id);
      while (static_cast<int>(window_related_.size()) > options_.WindowRelated()) window_related_.pop_front();
      WindowKeyframe a = MakeWindowKeyframe(e.pyramid, e.keyframe->map_from_kf, e.log_a, e.b);
      a.points = SelectWindowPoints(*e.pyramid, MatToVector(e.keyframe->inv_depth),
                                    MatToVector(e.keyframe->variance), options_.window);
      a.fixed = true;
      anchors_.emplace_back(e.keyframe->id, std::move(a));
      while (static_cast<int>(anchors_.size()) > max_anchors) anchors_.pop_front();
    }
    fk.edge_from_previous = e.edge_from_previous;
    if (fk.edge_from_previous && last_emitted_ && fk.edge_from_previous->from == last_emitted_->first)
      fk.edge_from_previous->from_from_to = last_emitted_->second.Inverse() * e.keyframe->map_from_kf;
    last_emitted_ = std::make_pair(e.keyframe->id, e.keyframe->map_from_kf);
    fk.keyframe = std::move(e.keyframe);
    window_.pop_front();
    out_->Push(std::move(fk));
    ++handed_on_;
  }
  if (chain_ends) {
    anchors_.clear();
    window_related_.clear();
  }
}


Rigid3d MappingStage::RefineWindow(const TrackedFrame& tf, double* log_a, double* b,
                                   std::optional<Eigen::Matrix<double, 6, 6>>* information) {
  *log_a = current_->log_a + std::log(std::max(1e-3f, tf.affine_a));
  *b = current_->b + std::exp(current_->log_a) * tf.affine_b;
  if (options_.window_keyframes < 2) return tf.frame_from_kf;
  // The window: anchors (fixed), pending keyframes, the current keyframe, the new frame.
  std::vector<WindowKeyframe> kfs;
  std::vector<std::optional<common::KeyframeId>> ids;  // none for the new frame
  for (const auto& [id, a] : anchors_) {
    kfs.push_back(a);
    ids.push_back(id);
  }
  const size_t n_anchors = kfs.size();
  for (const WindowEntry& e : window_) {
    WindowKeyframe w = MakeWindowKeyframe(e.pyramid, e.keyframe->map_from_kf, e.log_a, e.b);
    w.points = SelectWindowPoints(*e.pyramid, MatToVector(e.keyframe->inv_depth),
                                  MatToVector(e.keyframe->variance), options_.window);
    kfs.push_back(std::move(w));
    ids.push_back(e.keyframe->id);
  }
  {
    WindowKeyframe w = MakeWindowKeyframe(current_->frame->pyramid, current_->world_from_kf,
                                          current_->log_a, current_->b);
    std::vector<float> d, v;
    current_->depth->Export(&d, &v);
    w.points = SelectWindowPoints(*current_->frame->pyramid, d, v, options_.window);
    kfs.push_back(std::move(w));
    ids.push_back(current_->id);
  }
  const Sim3d world_from_frame = current_->world_from_kf * Sim3d(tf.frame_from_kf.Inverse());
  // The frame's brightness relative to the keyframe: tracking's a * I_frame + b ~ I_kf.
  kfs.push_back(MakeWindowKeyframe(tf.frame->pyramid, world_from_frame, *log_a, *b));
  ids.push_back(std::nullopt);
  kfs.front().fixed = true;  // an anchor, or the oldest keyframe at the start of a chain
  const WindowSummary sum = OptimiseWindow(camera_, &kfs, options_.window, tf.vignette.get());
  const size_t n_finished = n_anchors + window_.size();  // kfs[n_finished] is the current
  // Each keyframe's depth change: the median for the test below, the field (or the median)
  // for the rest of its depth.
  std::vector<DepthChange> changes(kfs.size());
  bool keep = sum.points > 0 && sum.final_cost < sum.initial_cost;
  for (size_t k = n_anchors; k < kfs.size() && keep; ++k) {
    changes[k] = options_.window_depth_field
                     ? DepthChange::Fit(kfs[k].points, camera_.width, camera_.height)
                     : DepthChange::Median(kfs[k].points);
    if (changes[k].median() > options_.window_max_scale_change ||
        changes[k].median() < 1.0 / options_.window_max_scale_change)
      keep = false;
  }
  DSLAM_VLOG(1, "mapping") << "window at frame " << tf.frame->index << ": " << sum.keyframes
                           << " keyframes, " << sum.points << " points, " << sum.residual_blocks
                           << " residual blocks, " << sum.iterations << " iterations, cost "
                           << sum.initial_cost << " -> " << sum.final_cost << ", median |r| "
                           << sum.initial_median_residual << " -> " << sum.final_median_residual
                           << " sigma, "
                           << sum.solve_ms << " ms, current depth x" << changes[n_finished].median()
                           << (keep ? "" : " (not kept)");
  if (!keep) return tf.frame_from_kf;
  // Back into the keyframes: poses (scale kept), brightness, depth (refined points, the
  // rest by the field fitted to their changes, window/depth_change.h).
  auto pose_of = [](const WindowKeyframe& w) {
    return Sim3d(w.world_from_kf.rotation, w.world_from_kf.translation, w.scale);
  };
  for (size_t k = n_anchors; k < n_finished; ++k) {
    WindowEntry& e = window_[k - n_anchors];
    e.keyframe->map_from_kf = pose_of(kfs[k]);
    e.log_a = kfs[k].log_a;
    e.b = kfs[k].b;
    const DepthChange& change = changes[k];
    if (!change.fitted()) {
      const float f = static_cast<float>(change.median());
      e.keyframe->inv_depth *= f;
      e.keyframe->variance *= f * f;
    } else {
      for (int y = 0; y < e.keyframe->inv_depth.rows; ++y) {
        float* d = e.keyframe->inv_depth.ptr<float>(y);
        float* v = e.keyframe->variance.ptr<float>(y);
        for (int x = 0; x < e.keyframe->inv_depth.cols; ++x) {
          if (!(d[x] > 0.f)) continue;  // no depth: nothing to scale
          const float f = static_cast<float>(change.At(x, y, d[x]));
          d[x] *= f;
          v[x] *= f * f;
        }
      }
    }
    for (const WindowPoint& p : kfs[k].points)
      if (p.refined && WriteBack(p)) {
        e.keyframe->inv_depth.at<float>(p.y, p.x) = static_cast<float>(p.refined_inv_depth);
        e.keyframe->variance.at<float>(p.y, p.x) = static_cast<float>(p.refined_variance);
      }
  }
  const WindowKeyframe& cur = kfs[n_finished];
  current_->world_from_kf = pose_of(cur);
  current_->log_a = cur.log_a;
  current_->b = cur.b;
  const DepthChange& change = changes[n_finished];
  if (!change.fitted())
    current_->depth->ScaleInvDepth(static_cast<float>(change.median()));
  else
    current_->depth->ScaleInvDepth(
        [&change](int x, int y, float d) { return static_cast<float>(change.At(x, y, d)); });
  for (const WindowPoint& p : cur.points)
    if (p.refined && WriteBack(p))
      current_->depth->SetHypothesis(p.x, p.y, static_cast<float>(p.refined_inv_depth),
                                     static_cast<float>(p.refined_variance),
                                     current_->depth->at(p.x, p.y).validity);
  *log_a = kfs.back().log_a;
  *b = kfs.back().b;
  // The odometry edge into the window's first free keyframe from the fixed one before it:
  // the window's information (the last solve with that pair: the keyframe is fixed next).
  size_t f = 0;
  while (f < kfs.size() && kfs[f].fixed) ++f;
  if (f >= 1 && f < kfs.size() && kfs[f].has_covariance && ids[f - 1]) {
    const Eigen::Matrix<double, 6, 6> info = RelativePoseInformation(kfs[f - 1], kfs[f]);
    if (info.allFinite()) {
      auto set = [&](std::optional<common::PoseGraphEdge>& edge) {
        if (edge && edge->from == *ids[f - 1]) edge->information.topLeftCorner<6, 6>() = info;
      };
      if (f < n_finished) set(window_[f - n_anchors].edge_from_previous);
      else if (f == n_finished) set(current_->edge_from_previous);
      else *information = info;
    }
  }
  // The frame's pose in the current keyframe's units.
  const Sim3d kf_from_frame = current_->world_from_kf.Inverse() * pose_of(kfs.back());
  return Rigid3d(kf_from_frame.rotation, kf_from_frame.translation).Inverse();
}

}  // namespace dslam::enode
