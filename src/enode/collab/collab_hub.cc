#include "enode/collab/collab_hub.h"

#include <algorithm>
#include <cmath>

#include "common/core/logging.h"
#include "enode/ar/ar_interaction.h"
#include "enode/ar/object_placement.h"
#include "enode/constraint_search/direct_refinement.h"
#include "enode/optimisation/pose_graph_optimiser.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "collab";

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

CollabHub::CollabHub(CollabHubOptions options, LoopEdgeSink loop_edges)
    : options_(std::move(options)),
      loop_edges_(std::move(loop_edges)),
      queue_(4096),
      state_(options_.node_id, nullptr) {
  own_graph_.node = options_.node_id;
}

CollabHub::~CollabHub() { Finish(); }

common::Status CollabHub::Start() {
  if (!options_.link.mnode.empty()) {
    link_ = std::make_unique<CollabLink>();
    options_.link.node_id = options_.node_id;
    DSLAM_RETURN_IF_ERROR(link_->Start(options_.link, [this](CollabEvent e) {
      // On an io thread: never blocks. A full queue refuses, and the link closes that one
      // connection (CollabLink::Sink).
      last_event_ns_.store(NowNs());
      const bool taken = queue_.TryPush(std::move(e));
      NotifyLinger();
      return taken;
    }));
    state_ = CollabState(options_.node_id, link_.get());
  }
  thread_ = std::thread([this] { Run(); });
  return common::Status::Ok();
}

void CollabHub::OnOwnKeyframe(std::shared_ptr<const common::Keyframe> keyframe) {
  queue_.Push(OwnKeyframe{std::move(keyframe)});
}

void CollabHub::OnOwnGraph(const common::PoseGraph& graph) { queue_.Push(OwnGraph{graph}); }

void CollabHub::OnArEdit(ArEdit edit, ArEditReply reply) {
  // Queued before Start() it waits for the thread; after Finish() the queue is closed.
  if (!queue_.TryPush(ArEditItem{std::move(edit), reply}))
    reply({common::Status::Error(queue_.closed() ? "the collaboration thread has stopped"
                                                 : "the collaboration thread is busy: try again"),
           std::nullopt});
}

void CollabHub::NotifyLinger() {
  // Taking the lock orders this with Linger()'s check, so no wake-up is lost.
  { std::lock_guard<std::mutex> lock(linger_mutex_); }
  linger_cv_.notify_all();
}

void CollabHub::Linger() {
  if (link_ && options_.linger_s > 0 && !end_linger_.load()) {
    // Wait for merges to complete (a map from every linked peer) and a quiet link.
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int64_t>(options_.linger_s * 1000));
    DSLAM_LOG(INFO, kModule) << "replay done; waiting up to " << options_.linger_s
                             << " s for merges to complete";
    constexpr int64_t kQuietNs = 1'500'000'000;
    std::unique_lock<std::mutex> lock(linger_mutex_);
    while (!end_linger_.load() && std::chrono::steady_clock::now() < deadline) {
      const int64_t since_event = NowNs() - last_event_ns_.load();
      const bool complete = merges_.load() > 0 && maps_received_.load() >= merges_.load();
      if (complete && since_event > kQuietNs) break;
      // Woken by every event; otherwise when the link would have been quiet long enough.
      const auto wake = complete ? std::chrono::steady_clock::now() +
                                       std::chrono::nanoseconds(kQuietNs - since_event + 1)
                                 : deadline;
      linger_cv_.wait_until(lock, std::min(wake, deadline));
    }
  }
}

void CollabHub::EndLinger() {
  end_linger_.store(true);
  NotifyLinger();
}

void CollabHub::Finish() {
  if (!thread_.joinable()) return;
  queue_.Close();
  thread_.join();
  if (link_) link_->Stop();
}

void CollabHub::Run() {
  while (auto item = queue_.Pop()) Handle(*item);
}

common::MapTransfer CollabHub::Snapshot() const {
  common::MapTransfer map;
  map.node = options_.node_id;
  std::map<common::KeyframeId, common::Sim3d> poses;
  for (const auto& v : own_graph_.vertices) poses[v.id] = v.map_from_kf;
  for (const auto& [id, kf] : own_keyframes_) {
    common::Keyframe copy = *kf;
    if (auto it = poses.find(id); it != poses.end()) copy.map_from_kf = it->second;
    map.keyframes.push_back(std::move(copy));
  }
  map.pose_graph = own_graph_;
  map.objects = own_objects_;
  return map;
}

void CollabHub::Handle(Item& item) {
  if (auto* own = std::get_if<OwnKeyframe>(&item)) {
    const common::Keyframe& kf = *own->keyframe;
    own_keyframes_[kf.id] = own->keyframe;
    if (own_graph_.vertices.empty() || own_graph_.vertices.back().id != kf.id)
      own_graph_.vertices.push_back({kf.id, kf.map_from_kf});
    state_.OnOwnKeyframe(kf);
    PlaceScripted(kf);
    NotifyMap(MapUpdate::Reason::kOwnKeyframe);
    return;
  }
  if (auto* graph = std::get_if<OwnGraph>(&item)) {
    own_graph_ = graph->graph;
    state_.OnOptimised(own_graph_);
    if (state_.merges() > 0) OptimiseJoined();
    NotifyMap(MapUpdate::Reason::kOptimised);
    return;
  }
  if (auto* edit = std::get_if<ArEditItem>(&item)) {
    const ArEditResult result = ApplyArEdit(edit->edit);
    if (result.status.ok()) NotifyMap(MapUpdate::Reason::kObjects);
    if (edit->reply) edit->reply(result);
    return;
  }
  const CollabEvent& event = std::get<CollabEvent>(item);
  if (std::holds_alternative<common::LoopClosureCommand>(event)) {
    // A new edge stays in own_graph_ for duplicate checks and goes to the optimisation thread.
    const size_t before = own_graph_.edges.size();
    state_.OnEvent(event, &own_graph_, [this] { return Snapshot(); });
    if (own_graph_.edges.size() > before) {
      RefineLoopEdge(&own_graph_.edges.back());
      loop_edges_(own_graph_.edges.back());
    }
    return;
  }
  const bool was_map = std::holds_alternative<PeerMessage>(event) &&
                       std::holds_alternative<common::MapTransfer>(std::get<PeerMessage>(event).message);
  const CollabEventResult r = state_.OnEvent(event, &own_graph_, [this] { return Snapshot(); });
  if (std::holds_alternative<common::MergeCommand>(event)) merges_.store(state_.merges());
  if (was_map) ++maps_received_;
  NotifyLinger();
  if (r.reoptimise && state_.merges() > 0) OptimiseJoined();
  if (std::holds_alternative<common::MergeCommand>(event))
    NotifyMap(MapUpdate::Reason::kMergeCommand);
  else if (was_map)
    NotifyMap(MapUpdate::Reason::kPeerMap);
  else if (std::holds_alternative<PeerMessage>(event))
    NotifyMap(MapUpdate::Reason::kPeerData);
}

MapUpdate CollabHub::MakeMapUpdate(MapUpdate::Reason reason) const {
  MapUpdate u;
  u.reason = reason;
  u.node = options_.node_id;
  u.merges = merges_.load();
  u.peer_maps = maps_received_.load();
  std::map<common::KeyframeId, common::Sim3d> poses;
  for (const auto& v : own_graph_.vertices) poses[v.id] = v.map_from_kf;
  for (const auto& [id, kf] : own_keyframes_) {
    auto it = poses.find(id);
    u.keyframes.push_back({kf, it != poses.end() ? it->second : kf->map_from_kf, options_.node_id});
  }
  const JoinedMap& joined = state_.joined();
  for (const common::KeyframePtr& kf : joined.PeerKeyframes())
    if (auto pose = joined.PeerKeyframePose(kf->id)) u.keyframes.push_back({kf, *pose, common::MapOwner(kf->id.node)});
  u.edges = state_.merges() > 0 ? joined.JoinGraph(own_graph_).edges : own_graph_.edges;
  u.objects = AllObjects();
  return u;
}

void CollabHub::NotifyMap(MapUpdate::Reason reason) {
  if (options_.on_map_update) options_.on_map_update(MakeMapUpdate(reason));
}

MapUpdate CollabHub::FinalMap() const { return MakeMapUpdate(MapUpdate::Reason::kFinal); }

const char* MapUpdateReasonName(MapUpdate::Reason reason) {
  switch (reason) {
    case MapUpdate::Reason::kOwnKeyframe: return "own keyframe";
    case MapUpdate::Reason::kOptimised: return "optimised";
    case MapUpdate::Reason::kMergeCommand: return "merge command";
    case MapUpdate::Reason::kPeerMap: return "peer map";
    case MapUpdate::Reason::kPeerData: return "peer data";
    case MapUpdate::Reason::kObjects: return "objects";
    case MapUpdate::Reason::kFinal: return "final";
  }
  return "?";
}

void CollabHub::RefineLoopEdge(common::PoseGraphEdge* edge) const {
  const auto a = own_keyframes_.find(edge->from), b = own_keyframes_.find(edge->to);
  if (a == own_keyframes_.end() || b == own_keyframes_.end()) return;
  const std::optional<DirectRefinement> d =
      RefineConstraintDirect(*a->second, *b->second, edge->from_from_to, DirectRefinementOptions());
  if (!d) {
    DSLAM_LOG(INFO, kModule) << "loop closure " << edge->from.ToString() << " - " << edge->to.ToString()
                             << ": direct alignment does not confirm it; kept with its feature weight";
    return;
  }
  // As strong as the enode's own constraints (constraint_search): the alignment's Hessian.
  const double feature_scale_information = edge->information(6, 6);
  edge->from_from_to = d->from_from_to;
  edge->information.setZero();
  edge->information.topLeftCorner<6, 6>() = d->information;
  edge->information(6, 6) = d->scale_information > 0 ? d->scale_information : feature_scale_information;
  DSLAM_LOG(INFO, kModule) << "loop closure " << edge->from.ToString() << " - " << edge->to.ToString()
                           << " refined by direct alignment (good " << d->good_fraction << ")";
}

void CollabHub::PlaceScripted(const common::Keyframe& kf) {
  if (first_timestamp_s_ < 0) first_timestamp_s_ = kf.timestamp_s;
  while (next_script_ < options_.ar_script.size()) {
    const ArCommand& c = options_.ar_script[next_script_];
    if (kf.timestamp_s - first_timestamp_s_ + 1e-9 < c.time_s) break;
    ++next_script_;
    if (c.kind == ArCommand::Kind::kRemove) {
      if (c.index >= 0 && static_cast<size_t>(c.index) < own_objects_.size()) {
        own_objects_[c.index].removed = true;
        state_.OnOwnObject(own_objects_[c.index]);
      }
      continue;
    }
    auto object = PlaceOnSurface(kf, kf.map_from_kf.Inverse(), kf.camera, {c.u, c.v}, {}, c.size_rel);
    if (!object.ok()) {
      DSLAM_LOG(WARNING, kModule) << "AR: cannot place an object at (" << c.u << ", " << c.v
                                  << ") on keyframe " << kf.id.ToString() << ": " << object.message();
      continue;
    }
    const common::VirtualObject& placed = AddOwnObject(*object);
    DSLAM_LOG(INFO, kModule) << "AR: cube " << placed.id << " placed on keyframe " << kf.id.ToString()
                             << " at pixel (" << c.u << ", " << c.v << ")";
  }
}

const common::VirtualObject& CollabHub::AddOwnObject(common::VirtualObject object) {
  object.owner = options_.node_id;
  object.id = (static_cast<uint64_t>(options_.node_id) << 32) | own_objects_.size();
  object.rgba = options_.node_id % 2 == 1 ? 0xff8020ffu : 0x2080ffffu;
  own_objects_.push_back(object);
  state_.OnOwnObject(object);
  return own_objects_.back();
}

ArEditResult CollabHub::ApplyArEdit(const ArEdit& edit) {
  if (edit.kind == ArEdit::Kind::kPlace) {
    if (!edit.surface.points_in_kf)
      return {common::Status::Error("AR: no keyframe depth to place on"), std::nullopt};
    auto object = PlaceOnPoints(*edit.surface.points_in_kf, edit.surface.keyframe,
                                edit.surface.cam_from_kf, edit.surface.camera, edit.pixel, {},
                                edit.size_rel);
    if (!object.ok()) {
      DSLAM_LOG(INFO, kModule) << "AR window: no cube at (" << edit.pixel.x() << ", " << edit.pixel.y()
                               << ") on keyframe " << edit.surface.keyframe.ToString() << ": "
                               << object.message();
      return {object.status(), std::nullopt};
    }
    const common::VirtualObject& placed = AddOwnObject(*object);
    DSLAM_LOG(INFO, kModule) << "AR window: cube " << ObjectName(placed.id) << " placed on keyframe "
                             << edit.surface.keyframe.ToString() << " at pixel (" << edit.pixel.x()
                             << ", " << edit.pixel.y() << ")";
    return {common::Status::Ok(), placed};
  }
  auto it = std::find_if(own_objects_.begin(), own_objects_.end(),
                         [&](const common::VirtualObject& o) { return o.id == edit.object; });
  if (it == own_objects_.end() || it->removed)
    return {common::Status::Error("AR: " + ObjectName(edit.object) +
                                  " is not one of this node's cubes"),
            std::nullopt};
  if (edit.kind == ArEdit::Kind::kRemove) {
    it->removed = true;
  } else {
    if (!(edit.factor > 0) || !std::isfinite(edit.factor))
      return {common::Status::Error("AR: bad size factor"), std::nullopt};
    it->size *= edit.factor;
  }
  state_.OnOwnObject(*it);
  DSLAM_LOG(INFO, kModule) << "AR window: cube " << ObjectName(it->id)
                           << (it->removed ? " removed" : " resized to " + std::to_string(it->size));
  return {common::Status::Ok(), *it};
}

void CollabHub::OptimiseJoined() {
  common::PoseGraph joined = state_.joined().JoinGraph(own_graph_);
  PoseGraphOptimiserOptions options;
  for (const auto& v : own_graph_.vertices) options.fixed.push_back(v.id);
  if (options.fixed.empty()) return;
  auto result = OptimisePoseGraph(joined, options);
  if (!result.ok()) {
    DSLAM_LOG(WARNING, kModule) << "joined pose graph not optimised: " << result.message();
    return;
  }
  state_.joined().ApplyOptimised(result->vertices);
  DSLAM_VLOG(1, kModule) << "joined graph: " << joined.vertices.size() << " keyframes, "
                         << result->summary.edges_used << " edges";
}

std::vector<JoinedKeyframePose> CollabHub::PeerKeyframePoses() const {
  return state_.joined().PeerKeyframePoses();
}

std::vector<common::VirtualObject> CollabHub::Objects() const { return AllObjects(); }

std::vector<common::VirtualObject> CollabHub::AllObjects() const {
  std::vector<common::VirtualObject> out = own_objects_;
  for (const auto& [id, o] : state_.joined().objects())
    if (o.owner != options_.node_id) out.push_back(o);
  return out;
}

CollabStats CollabHub::link_stats() const { return link_ ? link_->stats() : CollabStats(); }
int CollabHub::merges() const { return merges_.load(); }

}  // namespace dslam::enode
