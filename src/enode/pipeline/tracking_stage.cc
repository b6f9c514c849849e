#include "enode/pipeline/tracking_stage.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <sstream>

#include "common/core/logging.h"

namespace dslam::enode {

using common::Rigid3d;
using common::Sim3d;

void TrackingStage::Run() {
  while (std::optional<FramePtr> frame = frames_->Pop()) {
    recorder_->AddFrameIn();
    if (!ref_) {
      HandleUninitialised(*frame);
    } else {
      if (!options_.deterministic) ReceiveUpdates();
      WaitForKeyframe();
      TrackFrame(*frame, nullptr, /*replaying=*/false);
    }
    if (options_.progress_every > 0 && ((*frame)->index + 1) % options_.progress_every == 0) {
      const RunSnapshot s = recorder_->Snapshot();
      DSLAM_LOG(INFO, "tracking") << "frame " << (*frame)->index + 1 << ": tracked "
                                  << s.frames.size() << ", lost " << s.tracking_lost
                                  << (ref_ ? ", keyframe " + ref_->id.ToString()
                                           : std::string(", not initialised: ") +
                                                 initializer_.last_reason());
    }
  }
  if (!ref_) {
    std::ostringstream msg;
    msg << "not initialised: no two frames with enough parallax (best median parallax "
        << initializer_.best_parallax_deg() << " deg, need "
        << options_.initializer.min_parallax_deg << " deg; last: " << initializer_.last_reason()
        << ")";
    if (map_built_) {
      // The map before the loss stands: only the sub-map started after it is missing.
      DSLAM_LOG(WARNING, "tracking") << "the last sub-map was " << msg.str()
                                     << "; the map built before the loss is kept";
      recorder_->SetSubmapNotInitialised("sub-map " + msg.str());
    } else {
      recorder_->SetInitialised(false, msg.str());
    }
  }
  AwaitReplies(0);
  if (keyframe_waits_ > 0)
    DSLAM_LOG(INFO, "tracking") << keyframe_waits_ << " times waited for a new keyframe "
                                << "(the camera was leaving the keyframe's view)";
  mapping_->Close();
}

namespace {

// Frames wait in the two-view start's buffer without their pyramids (14 MB a frame at
// 1226x370, and a start can take tens of frames: fresh memory the kernel faults in page by
// page); a buffered frame's pyramid is built again, to the same values, when it is used.
FramePtr WithoutPyramid(const FramePtr& frame) {
  auto packet = std::make_shared<FramePacket>(*frame);
  packet->pyramid.reset();
  return packet;
}

FramePtr WithPyramid(const FramePtr& frame, int levels) {
  if (frame->pyramid) return frame;
  auto packet = std::make_shared<FramePacket>(*frame);
  packet->pyramid = std::make_shared<common::ImagePyramid>(packet->image, levels);
  return packet;
}

}  // namespace

void TrackingStage::HandleUninitialised(const FramePtr& frame) {
  if (index_ && start_relocalise_tried_ < options_.start_relocalise_frames) {
    ++start_relocalise_tried_;
    if (TryRelocalise(frame)) {
      DSLAM_LOG(INFO, "tracking") << "continuing the loaded map from frame " << frame->index;
      map_built_ = true;
      recorder_->SetInitialised(true, "relocalised into the loaded map at frame " +
                                          std::to_string(frame->index));
      return;
    }
    if (start_relocalise_tried_ == options_.start_relocalise_frames)
      DSLAM_LOG(WARNING, "tracking")
          << "none of the first " << start_relocalise_tried_
          << " frames relocalised into the loaded map; starting a new map by two-view "
             "initialisation (linked to the loaded one only by a later relocalisation or loop "
             "closure)";
    return;
  }
  init_buffer_.push_back(WithoutPyramid(frame));
  std::optional<TwoViewResult> tv = initializer_.AddFrame(frame->index, frame->image);
  while (!init_buffer_.empty() && init_buffer_.front()->index < initializer_.reference_id())
    init_buffer_.pop_front();
  if (!tv) return;
  const int levels = frame->pyramid->num_levels();
  init_buffer_.back() = frame;
  init_buffer_.front() = WithPyramid(init_buffer_.front(), levels);
  // The second view is the newest frame, or an earlier one when the reference's corners
  // were lost first (TwoViewInitializer's last chance): the frames after it are tracked too.
  int second_pos = static_cast<int>(init_buffer_.size()) - 1;
  while (second_pos > 1 && init_buffer_[second_pos]->index != tv->second_id) --second_pos;
  init_buffer_[second_pos] = WithPyramid(init_buffer_[second_pos], levels);
  DSLAM_LOG(INFO, "tracking") << "two-view initialisation between frames " << tv->reference_id
                              << " and " << tv->second_id << ": " << tv->inliers
                              << " inliers, median parallax " << tv->median_parallax_deg << " deg";
  DSLAM_VLOG(1, "tracking") << "two-view second_from_kf t = "
                            << tv->second_from_reference.translation.transpose() << " w = "
                            << tv->second_from_reference.Log().tail<3>().transpose();
  const FramePtr kf_frame = init_buffer_.front();
  InitRequest req;
  req.keyframe = kf_frame;
  req.second = init_buffer_[second_pos];
  req.second_from_kf = tv->second_from_reference;
  req.seeds = std::move(tv->seeds);
  const bool starts_submap = submap_pending_;
  req.new_submap = starts_submap;
  submap_pending_ = false;
  const Rigid3d unit_second_from_kf = tv->second_from_reference;
  AwaitReplies(0);
  mapping_->Push(MappingRequest(std::move(req)));
  // The first keyframe is needed before anything can be tracked: wait for it. After a
  // sub-map start (asynchronous mode) snapshots of the lost map may still be queued: the
  // answer to the request is the one with the two-view pose.
  std::optional<MappingUpdate> up;
  do {
    up = updates_->Pop();
  } while (up && starts_submap && !up->second_from_kf);
  if (!up || !up->reference) return;
  const Rigid3d second_from_kf = up->second_from_kf.value_or(unit_second_from_kf);
  Apply(*up);
  map_built_ = true;
  if (!starts_submap)
    recorder_->SetInitialised(true, "initialised from frames " + std::to_string(tv->reference_id) +
                                        " and " + std::to_string(tv->second_id));
  else
    DSLAM_LOG(INFO, "tracking") << "sub-map started at keyframe " << ref_->id.ToString()
                                << " (frames " << tv->reference_id << " and " << tv->second_id << ")";
  // The keyframe itself, then the buffered frames with guesses interpolated along the
  // two-view motion up to the second frame (extrapolated after it).
  recorder_->AddFrame({kf_frame->index, kf_frame->timestamp_s, ref_->id, Rigid3d()});
  const int n = static_cast<int>(init_buffer_.size()) - 1;
  last_from_kf_ = Rigid3d();
  have_prev_ = false;
  const Eigen::Matrix<double, 6, 1> xi = second_from_kf.Log();
  const common::KeyframeId first_kf = ref_->id;
  for (int i = 1; i <= n; ++i) {
    // Interpolated along the two-view motion, in the first keyframe's coordinates (a
    // keyframe made meanwhile has others: then constant velocity alone guesses).
    const Rigid3d guess = Rigid3d::Exp(xi * (static_cast<double>(i) / second_pos));
    // Asynchronous mode: keyframes made meanwhile are taken up here too, not only once the
    // buffer is replayed (a live camera has moved on by then).
    if (!options_.deterministic) ReceiveUpdates();
    WaitForKeyframe();
    TrackFrame(WithPyramid(init_buffer_[i], levels),
               ref_->id == first_kf ? &guess : nullptr, /*replaying=*/true);
  }
  init_buffer_.clear();
}

void TrackingStage::SwitchReference(TrackingReferencePtr ref) {
  if (ref_ && ref->id != ref_->id) {
    // Re-express the motion state in the new keyframe: new_from_old is a Sim(3); the
    // rigid camera poses keep their rotation and take the scaled translation.
    const Sim3d new_from_old = ref->world_from_kf.Inverse() * ref_->world_from_kf;
    auto convert = [&](const Rigid3d& frame_from_old) {
      const Sim3d new_from_frame = new_from_old * Sim3d(frame_from_old.Inverse());
      return Rigid3d(new_from_frame.rotation, new_from_frame.translation).Inverse();
    };
    last_from_kf_ = convert(last_from_kf_);
    prev_from_kf_ = convert(prev_from_kf_);
    keyframe_pending_ = false;
    last_inside_fraction_ = 1.f;
  }
  ref_ = std::move(ref);
}

void TrackingStage::Apply(const MappingUpdate& up) {
  keyframes_handed_on_ = std::max(keyframes_handed_on_, up.keyframes_handed_on);
  if (up.reference) SwitchReference(up.reference);
}

bool TrackingStage::TryRelocalise(const FramePtr& frame) {
  AwaitReplies(0);
  if (options_.deterministic &&
      !index_->WaitForProcessed(keyframes_handed_on_, options_.relocalise_wait_s)) {
    DSLAM_LOG(WARNING, "tracking") << "constraint search is behind; relocalising without "
                                   << "its newest keyframes";
    recorder_->AddRelocaliseWaitTimeout();
  }
  common::KeyframePtr kf;
  const common::Result<Relocalisation> r = index_->Relocalise(frame->image, camera_, &kf);
  if (!r.ok() || !kf) {
    DSLAM_VLOG(1, "tracking") << "frame " << frame->index << ": " << r.message();
    return false;
  }
  mapping_->Push(MappingRequest(RelocaliseRequest{frame, kf, r->frame_from_kf}));
  // Mapping answers after any frames still queued before the request.
  while (std::optional<MappingUpdate> up = updates_->Pop()) {
    if (!up->relocalised) {
      Apply(*up);
      continue;
    }
    if (!*up->relocalised || !up->reference) {
      Apply(*up);
      return false;
    }
    Apply(*up);
    last_from_kf_ = prev_from_kf_ = Rigid3d();
    have_prev_ = false;
    affine_a_ = 1.f;  // the new keyframe is the frame itself
    affine_b_ = 0.f;
    lost_run_ = 0;
    recorder_->AddRelocalisation();
    recorder_->AddFrame({frame->index, frame->timestamp_s, ref_->id, Rigid3d()});
    DSLAM_LOG(INFO, "tracking") << "frame " << frame->index << " relocalised against keyframe "
                                << r->keyframe.ToString() << " (" << r->inliers
                                << " inliers); continuing from keyframe " << ref_->id.ToString();
    return true;
  }
  return false;
}

void TrackingStage::StartSubmap(const FramePtr& frame) {
  AwaitReplies(0);  // the lost map's last answers, before its reference is dropped
  DSLAM_LOG(WARNING, "tracking") << "lost since t = " << lost_since_s_ << " s and not relocalised: "
                                 << "frame " << frame->index << " starts a new sub-map (keyframe "
                                 << ref_->id.ToString() << " was the last of the lost one)";
  recorder_->AddSubmap();
  ref_.reset();
  initializer_ = TwoViewInitializer(camera_, options_.initializer);
  init_buffer_.clear();
  last_from_kf_ = prev_from_kf_ = Rigid3d();
  have_prev_ = false;
  affine_a_ = 1.f;
  affine_b_ = 0.f;
  last_inlier_fraction_ = 0.f;
  keyframe_pending_ = false;
  last_keyframe_request_s_ = -1.0;
  lost_run_ = 0;
  suspect_run_ = 0;
  submap_pending_ = true;
}

bool TrackingStage::WaitForKeyframe(bool lost) {
  if (options_.deterministic || !keyframe_pending_ || !ref_) return false;
  const bool leaving = options_.wait_inside_fraction > 0 && last_inside_fraction_ < options_.wait_inside_fraction;
  const bool late = options_.max_pending_frames > 0 && pending_frames_ >= options_.max_pending_frames;
  if (!lost && !leaving && !late) return false;
  ++keyframe_waits_;
  const common::KeyframeId old = ref_->id;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(options_.keyframe_wait_s);
  while (ref_->id == old) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::steady_clock::duration::zero()) break;
    std::optional<MappingUpdate> up = updates_->PopFor(left);
    if (!up) break;
    Apply(*up);
  }
  DSLAM_VLOG(1, "tracking") << "waited for a new keyframe: "
                            << (ref_->id == old ? "none came" : "now " + ref_->id.ToString());
  return ref_->id != old;
}

void TrackingStage::AwaitReplies(int keep) {
  while (replies_due_ > keep) {
    std::optional<MappingUpdate> up = updates_->Pop();
    if (!up) {
      replies_due_ = 0;
      return;
    }
    --replies_due_;
    Apply(*up);
  }
}

bool TrackingStage::ReceiveUpdates() {
  std::optional<MappingUpdate> latest;
  while (std::optional<MappingUpdate> u = updates_->TryPop()) latest = std::move(u);
  if (latest) Apply(*latest);
  return latest.has_value();
}

float TexturedFraction(const common::ImagePyramid& pyramid, float min_gradient) {
  const common::ImageLevel& level = pyramid.level(std::min(1, pyramid.num_levels() - 1));
  const float g2 = min_gradient * min_gradient;
  size_t textured = 0;
  for (float v : level.gradient_sq) textured += v >= g2;
  return level.gradient_sq.empty() ? 0.f : static_cast<float>(textured) / level.gradient_sq.size();
}

void TrackingStage::HandleLost(const FramePtr& frame, bool may_recover, bool may_start_submap,
                               const std::string& why) {
  ++lost_run_;
  if (lost_run_ == 1) lost_since_s_ = frame->timestamp_s;
  const int since = lost_run_ - options_.relocalise_after_lost;
  if (index_ && may_recover && since >= 0 && since % std::max(1, options_.relocalise_every) == 0 &&
      TryRelocalise(frame))
    return;
  recorder_->AddLost();
  DSLAM_LOG(WARNING, "tracking") << "frame " << frame->index << " lost (" << why << ")";
  if (options_.new_submap_after_lost_s > 0 && may_start_submap &&
      frame->timestamp_s - lost_since_s_ >= options_.new_submap_after_lost_s)
    StartSubmap(frame);
}

void TrackingStage::TrackFrame(const FramePtr& frame, const Rigid3d* interpolated, bool replaying) {
  // A frame without texture (covered lens, darkness) cannot be aligned: a direct tracker
  // would still fit it with a brightness change, and a keyframe made from it ruins the map.
  if (!replaying && options_.min_textured_fraction > 0) {
    const float textured = TexturedFraction(*frame->pyramid, options_.textured_gradient);
    if (textured < options_.min_textured_fraction) {
      HandleLost(frame, false, true, "no texture: " + std::to_string(100 * textured) + " % of pixels");
      return;
    }
  }
  // Constant velocity: the motion last <- prev applied once more.
  // The motion between the last two tracked frames, scaled to the time since the last one:
  // frames lost or dropped in between (a live camera tracking cannot keep up with, a turn
  // that lost a frame) do not stop the camera.
  Rigid3d motion = have_prev_ ? last_from_kf_ * prev_from_kf_.Inverse() : Rigid3d();
  const Rigid3d frame_motion = motion;
  bool extrapolated = false;
  if (have_prev_ && last_ts_ > prev_ts_ && frame->timestamp_s > last_ts_) {
    const double steps = std::min((frame->timestamp_s - last_ts_) / (last_ts_ - prev_ts_),
                                  options_.max_extrapolation_steps);
    extrapolated = steps > 1.5;
    if (extrapolated) motion = Rigid3d::Exp(steps * motion.Log());
  }
  // Constant velocity guesses; other motions a real camera makes (stopping, slowing,
  // speeding up) are the alternatives. A frame replayed after the two-view start is guessed
  // by its pose interpolated along the two-view motion, and when that alignment falls short,
  // from the second replayed frame on, by constant velocity before the hypotheses are
  // searched: the motion of the frame before follows a camera that speeds up or turns during
  // the start (KITTI 07: the car accelerates from rest into a turn, and the interpolation is
  // 4-5 deg off on frames 8-24).
  Rigid3d guess = motion * last_from_kf_;
  std::vector<Rigid3d> alternatives = {last_from_kf_, motion * motion * last_from_kf_,
                                       Rigid3d::Exp(0.5 * motion.Log()) * last_from_kf_};
  if (extrapolated) alternatives.push_back(frame_motion * last_from_kf_);
  const Rigid3d constant_velocity = guess;
  const Rigid3d* second_guess = nullptr;
  if (interpolated) {
    if (have_prev_) second_guess = &constant_velocity;
    guess = *interpolated;
  }
  const auto t0 = std::chrono::steady_clock::now();
  DirectTracker& tracker = replaying && !options_.deterministic ? replay_tracker_ : tracker_;
  tracker.HoldRotation(options_.rotation_oracle && ref_->timestamp_s >= 0.0
                           ? options_.rotation_oracle->Rotation(frame->timestamp_s, ref_->timestamp_s)
                           : std::nullopt);
  const TrackResult res = tracker.Track(*ref_, *frame->pyramid, guess, affine_a_, affine_b_,
                                        alternatives, last_inlier_fraction_, second_guess);
  tracker.HoldRotation(std::nullopt);
  if (res.searched) recorder_->AddHypothesisFrame();
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  recorder_->AddTrackingTime(ms);
  DSLAM_VLOG(1, "tracking") << "frame " << frame->index << " against " << ref_->id.ToString()
                            << (keyframe_pending_ ? " (keyframe pending)" : "") << " good " << res.good_fraction
                            << " inside " << res.inside_fraction << " inliers "
                            << res.inlier_fraction << " score " << res.score << " attempts " << res.attempts
                            << " " << ms << " ms";
  // Lost against the old keyframe while a new one is being made (the camera left the old
  // one's view, or frames were dropped meanwhile): the same frame against the new one.
  if (res.lost && WaitForKeyframe(/*lost=*/true)) {
    TrackFrame(frame, nullptr, replaying);
    return;
  }
  if (res.lost) {
    HandleLost(frame, !replaying, !replaying,
               "inliers " + std::to_string(res.inlier_fraction) + " of the " +
                   std::to_string(res.inside_fraction) + " of points inside");
    return;
  }
  // A sudden drop of the inlier fraction among the points in view (after the tracker's
  // hypotheses) means the camera jumped or the view changed: the pose may be a wrong local
  // minimum. Try relocalising, and never make a keyframe from such a frame. (Points leaving
  // the view in a turn lower the good fraction, not the inlier fraction.)
  const bool suspect = !replaying && last_inlier_fraction_ > 0.f &&
                       res.inlier_fraction < options_.suspect_ratio * last_inlier_fraction_;
  if (suspect && index_ && TryRelocalise(frame)) return;
  // The good fraction expected of the next frame follows trusted frames only, unless the
  // drop persists (the view really changed).
  suspect_run_ = suspect ? suspect_run_ + 1 : 0;
  const bool trust = !suspect || suspect_run_ > options_.max_suspect_frames;
  lost_run_ = 0;
  prev_from_kf_ = last_from_kf_;
  have_prev_ = true;
  last_from_kf_ = res.frame_from_kf;
  prev_ts_ = last_ts_;
  last_ts_ = frame->timestamp_s;
  affine_a_ = res.affine_a;
  affine_b_ = res.affine_b;
  if (trust) last_inlier_fraction_ = res.inlier_fraction;
  if (trust && vignette_.options().enabled) {
    const bool was_applied = !vignette_.current().identity();
    vignette_.Add(tracker.SampleVignette(*ref_, *frame->pyramid, res, vignette_.fitted(), vignette_.options()));
    recorder_->SetVignette(vignette_.estimate().sum(), !vignette_.current().identity());
    if (was_applied != !vignette_.current().identity())
      DSLAM_LOG(INFO, "tracking") << "vignetting " << (was_applied ? "no longer applied" : "learnt")
                                  << " at frame " << frame->index << ": the corners "
                                  << 100.0 * (1.0 - std::exp(vignette_.estimate().sum())) << " % darker";
    tracker_.SetVignette(vignette_.current());
    replay_tracker_.SetVignette(vignette_.current());
    if (frame->index % std::max(1, options_.progress_every) == 0)
      DSLAM_VLOG(1, "tracking") << "vignette fit after " << vignette_.frames() << " frames: v1 "
                                << vignette_.estimate()(0) << " v2 " << vignette_.estimate()(1)
                                << (vignette_.current().identity() ? " (not applied)" : "");
  }
  last_inside_fraction_ = res.inside_fraction;
  ++tracked_;
  recorder_->AddFrame({frame->index, frame->timestamp_s, ref_->id, res.frame_from_kf});
  recorder_->SetCurrentView({frame, ref_, res.frame_from_kf});

  const double dist = res.frame_from_kf.translation.norm() * ref_->mean_inv_depth;
  const double rot_deg = common::RotationAngle(res.frame_from_kf.rotation) * 180.0 / M_PI;
  if (last_keyframe_request_s_ < 0) last_keyframe_request_s_ = frame->timestamp_s;
  // Time-based keyframes only once the camera has moved a little (none while at rest).
  const bool stale = options_.keyframe_max_interval_s > 0 &&
                     frame->timestamp_s - last_keyframe_request_s_ > options_.keyframe_max_interval_s &&
                     dist > 0.25 * options_.keyframe_distance;
  const bool need_kf = !keyframe_pending_ && !suspect && (dist > options_.keyframe_distance ||
                                              rot_deg > options_.keyframe_rotation_deg ||
                                              res.inside_fraction < options_.min_inside_fraction ||
                                              stale);
  // Frames tracked out of order (those before the two-view start) never move the clock back.
  if (need_kf) last_keyframe_request_s_ = std::max(last_keyframe_request_s_, frame->timestamp_s);
  TrackedFrame tf;
  tf.frame = frame;
  tf.kf = ref_->id;
  tf.frame_from_kf = res.frame_from_kf;
  tf.affine_a = res.affine_a;
  tf.affine_b = res.affine_b;
  tf.make_keyframe = need_kf;
  tf.information = res.information;
  if (!tracker_.vignette().identity()) tf.vignette = std::make_shared<const common::Vignette>(tracker_.vignette());
  if (need_kf) {
    keyframe_pending_ = true;
    pending_frames_ = 0;
  } else if (keyframe_pending_) {
    ++pending_frames_;
  }
  if (options_.deterministic) {
    mapping_->Push(MappingRequest(std::move(tf)));
    ++replies_due_;
    AwaitReplies(need_kf ? 0 : std::max(0, options_.mapping_lag));
    keyframe_pending_ = false;
  } else if (need_kf) {
    mapping_->Push(MappingRequest(std::move(tf)));  // a keyframe request is never dropped
  } else if (!keyframe_pending_) {
    // (While a keyframe is being made, frames tracked against the old one come too late to
    // refine its depth: they are not sent.)
    mapping_->TryPush(MappingRequest(std::move(tf)));  // mapping behind: skip this frame
  }
}

}  // namespace dslam::enode
