#include "enode/collab/collab_hub.h"

#include <algorithm>
#include <cmath>

#include "common/core/logging.h"
#include "enode/ar/ar_interaction.h"
#include "enode/ar/object_placement.h"

namespace dslam::enode {
namespace {
constexpr const char* kModule = "collab";

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

CollabHub::CollabHub(CollabHubOptions options, common::BoundedQueue<OptimisationInput>* optimiser)
    : options_(std::move(options)),
      optimiser_(optimiser),
      queue_(4096),
      state_(options_.node_id, nullptr),
      objects_(options_.node_id) {
  auto empty = std::make_shared<common::PoseGraph>();
  empty->node = options_.node_id;
  own_graph_ = std::move(empty);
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

void CollabHub::OnOwnGraph(std::shared_ptr<const common::PoseGraph> graph) {
  queue_.Push(OwnGraph{std::move(graph)});
}

void CollabHub::OnPeerPoses(std::vector<common::PoseGraphVertex> poses) {
  queue_.Push(PeerPoses{std::move(poses)});
}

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
  // While something waits for the optimisation thread's queue, wake now and then to offer it
  // again (its queue has no wake-up for producers that must not block).
  constexpr auto kRetry = std::chrono::milliseconds(20);
  while (true) {
    std::optional<Item> item = to_optimiser_.empty() ? queue_.Pop() : queue_.PopFor(kRetry);
    if (item) {
      Handle(*item);
    } else if (queue_.closed()) {
      break;
    }
    FlushToOptimiser();
  }
}

void CollabHub::ToOptimiser(OptimisationInput input) {
  if (!optimiser_) return;
  if (std::holds_alternative<PeerGraph>(input))
    to_optimiser_.erase(std::remove_if(to_optimiser_.begin(), to_optimiser_.end(),
                                       [](const OptimisationInput& i) {
                                         return std::holds_alternative<PeerGraph>(i);
                                       }),
                        to_optimiser_.end());
  to_optimiser_.push_back(std::move(input));
  FlushToOptimiser();
}

void CollabHub::FlushToOptimiser() {
  while (!to_optimiser_.empty()) {
    if (optimiser_->TryPush(to_optimiser_.front())) {
      to_optimiser_.pop_front();
      continue;
    }
    if (optimiser_->closed()) {
      DSLAM_LOG(INFO, kModule) << to_optimiser_.size()
                               << " loop closure / joined-graph update(s) arrived after the pose graph's "
                                  "last optimisation: not applied";
      to_optimiser_.clear();
    }
    return;
  }
}

common::MapTransfer CollabHub::Snapshot() const {
  common::MapTransfer map;
  map.node = options_.node_id;
  std::map<common::KeyframeId, common::Sim3d> poses;
  for (const auto& v : own_graph_->vertices) poses[v.id] = v.map_from_kf;
  for (const auto& [id, kf] : own_keyframes_) {
    common::Keyframe copy = *kf;
    if (auto it = poses.find(id); it != poses.end()) copy.map_from_kf = it->second;
    map.keyframes.push_back(std::move(copy));
  }
  map.pose_graph = *own_graph_;
  map.objects = objects_.objects();
  return map;
}

void CollabHub::Handle(Item& item) {
  if (auto* own = std::get_if<OwnKeyframe>(&item)) {
    const common::Keyframe& kf = *own->keyframe;
    own_keyframes_[kf.id] = own->keyframe;
    state_.OnOwnKeyframe(kf);
    PlaceScripted(kf);
    NotifyMap(MapUpdate::Reason::kOwnKeyframe);
    return;
  }
  if (auto* graph = std::get_if<OwnGraph>(&item)) {
    own_graph_ = std::move(graph->graph);
    state_.OnOptimised(*own_graph_);
    NotifyMap(MapUpdate::Reason::kOptimised);
    return;
  }
  if (auto* peers = std::get_if<PeerPoses>(&item)) {
    state_.joined().ApplyOptimised(peers->vertices);
    ReportMergeMovement();
    NotifyMap(MapUpdate::Reason::kOptimised);
    return;
  }
  if (auto* edit = std::get_if<ArEditItem>(&item)) {
    const ArEditResult result = ApplyArEdit(edit->edit);
    if (result.status.ok()) NotifyMap(MapUpdate::Reason::kObjects);
    if (edit->reply) edit->reply(result);
    return;
  }
  HandleEvent(std::get<CollabEvent>(item));
}

void CollabHub::HandleEvent(const CollabEvent& event) {
  if (const auto* lc = std::get_if<common::LoopClosureCommand>(&event)) {
    const bool own_a = common::MapOwner(lc->a.node) == options_.node_id;
    const bool own_b = common::MapOwner(lc->b.node) == options_.node_id;
    if (own_a && own_b) {
      ToOptimiser(*lc);  // the optimisation thread checks, refines and inserts it
      return;
    }
    // Across our map and a merged peer's: one more edge of the joined graph.
    common::KeyframeCorrespondence pair;
    pair.own = own_a ? lc->a : lc->b;
    pair.peer = own_a ? lc->b : lc->a;
    pair.own_from_peer = own_a ? lc->a_from_b : lc->a_from_b.Inverse();
    pair.inliers = lc->inliers;
    const size_t edges_before = state_.joined().NumInterMapEdges();
    const common::Result<bool> added = state_.joined().AddInterMapEdge(pair);
    if (!added.ok()) {
      DSLAM_LOG(WARNING, kModule) << "loop closure " << lc->a.ToString() << " - " << lc->b.ToString()
                                  << " ignored: " << added.message();
    } else if (*added) {
      if (state_.joined().NumInterMapEdges() > edges_before)
        DSLAM_LOG(INFO, kModule) << "edge " << pair.own.ToString() << " - " << pair.peer.ToString() << " ("
                                 << pair.inliers << " inliers) joins the merged maps' graph ("
                                 << state_.joined().NumInterMapEdges() << " since the merges)";
      else
        DSLAM_VLOG(1, kModule) << "edge " << pair.own.ToString() << " - " << pair.peer.ToString()
                               << " updated to the mnode's new fit of the maps' transform";
      ToOptimiser(PeerGraph{std::make_shared<const common::PoseGraph>(state_.joined().PeerPart())});
    }
    return;
  }
  const bool was_map = std::holds_alternative<PeerMessage>(event) &&
                       std::holds_alternative<common::MapTransfer>(std::get<PeerMessage>(event).message);
  const CollabEventResult r = state_.OnEvent(event, [this] { return Snapshot(); });
  if (std::holds_alternative<common::MergeCommand>(event)) merges_.store(state_.merges());
  if (was_map) ++maps_received_;
  NotifyLinger();
  if (r.reoptimise && state_.merges() > 0)
    ToOptimiser(PeerGraph{std::make_shared<const common::PoseGraph>(state_.joined().PeerPart())});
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
  for (const auto& v : own_graph_->vertices) poses[v.id] = v.map_from_kf;
  for (const auto& [id, kf] : own_keyframes_) {
    auto it = poses.find(id);
    u.keyframes.push_back({kf, it != poses.end() ? it->second : kf->map_from_kf, options_.node_id});
  }
  const JoinedMap& joined = state_.joined();
  for (const common::KeyframePtr& kf : joined.PeerKeyframes())
    if (auto pose = joined.PeerKeyframePose(kf->id)) u.keyframes.push_back({kf, *pose, common::MapOwner(kf->id.node)});
  u.edges = own_graph_->edges;
  if (state_.merges() > 0) {
    const std::vector<common::PoseGraphEdge> peer_edges = joined.PeerEdges();
    u.edges.insert(u.edges.end(), peer_edges.begin(), peer_edges.end());
  }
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

void CollabHub::PlaceScripted(const common::Keyframe& kf) {
  if (first_timestamp_s_ < 0) first_timestamp_s_ = kf.timestamp_s;
  while (next_script_ < options_.ar_script.size()) {
    const ArCommand& c = options_.ar_script[next_script_];
    if (kf.timestamp_s - first_timestamp_s_ + 1e-9 < c.time_s) break;
    ++next_script_;
    if (c.kind == ArCommand::Kind::kRemove) {
      if (const auto removed = objects_.RemoveAt(c.index); removed.ok()) state_.OnOwnObject(*removed);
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
  const common::VirtualObject& placed = objects_.Add(std::move(object));
  state_.OnOwnObject(placed);
  return placed;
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
  const common::Result<common::VirtualObject> changed = edit.kind == ArEdit::Kind::kRemove
                                                           ? objects_.Remove(edit.object)
                                                           : objects_.Resize(edit.object, edit.factor);
  if (!changed.ok()) return {changed.status(), std::nullopt};
  state_.OnOwnObject(*changed);
  DSLAM_LOG(INFO, kModule) << "AR window: cube " << ObjectName(changed->id)
                           << (changed->removed ? " removed" : " resized to " + std::to_string(changed->size));
  return {common::Status::Ok(), *changed};
}

void CollabHub::ReportMergeMovement() {
  for (uint32_t peer : state_.joined().Links()) {
    const JoinedMap::Movement m = state_.joined().MergeMovement(peer);
    if (m.keyframes == 0) continue;
    MergeMoved& last = merge_moved_[peer];
    // Logged when it has moved on by a tenth of a degree or 1 % of the scene's unit since.
    if (std::abs(m.rotation_deg - last.rotation_deg) > 0.1 || std::abs(m.translation - last.translation) > 0.01)
      DSLAM_LOG(INFO, kModule) << "merge with node " << peer << " moved since its decision by "
                               << m.translation << " (map units) and " << m.rotation_deg
                               << " deg (median over " << m.keyframes << " of its keyframes)";
    last = {peer, m.keyframes, m.translation, m.rotation_deg};
  }
}

std::vector<CollabHub::MergeMoved> CollabHub::MergeMovements() const {
  std::vector<MergeMoved> out;
  for (const auto& [peer, m] : merge_moved_) out.push_back(m);
  return out;
}

std::vector<JoinedKeyframePose> CollabHub::PeerKeyframePoses() const {
  return state_.joined().PeerKeyframePoses();
}

std::vector<common::VirtualObject> CollabHub::Objects() const { return AllObjects(); }

std::vector<common::VirtualObject> CollabHub::AllObjects() const {
  std::vector<common::VirtualObject> out = objects_.objects();
  for (const auto& [id, o] : state_.joined().objects())
    if (o.owner != options_.node_id) out.push_back(o);
  return out;
}

CollabStats CollabHub::link_stats() const { return link_ ? link_->stats() : CollabStats(); }
int CollabHub::merges() const { return merges_.load(); }

}  // namespace dslam::enode
