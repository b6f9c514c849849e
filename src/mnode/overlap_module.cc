#include "mnode/overlap_module.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "common/core/logging.h"
#include "common/core/percentile.h"
#include "common/features/keyframe_match.h"

namespace dslam::mnode {
namespace {
constexpr const char* kModule = "overlap";
}

OverlapModule::OverlapModule(OverlapModuleOptions options, CommandChannel* channel, EventLog* log)
    : options_(std::move(options)),
      channel_(channel),
      log_(log),
      detector_(options_.detector),
      planner_(options_.fusion, log) {
  planner_.SetTimestampLookup([this](common::KeyframeId id) -> std::optional<double> {
    const auto kf = detector_.Find(id);
    if (!kf) return std::nullopt;
    return kf->timestamp_s;
  });
  planner_.SetMergeRecorder([this](const OutgoingCommand& a, const OutgoingCommand& b) {
    return channel_->RecordMerge(a.to_node, std::get<common::MergeCommand>(a.command), b.to_node,
                                 std::get<common::MergeCommand>(b.command));
  });
}

OverlapModule::~OverlapModule() { Stop(); }

void OverlapModule::Restore(const PersistedState& state) {
  CHECK(!thread_.joinable()) << "Restore before Start";
  for (const auto& full : state.keyframes) {
    const common::KeyframePtr kf = MatchingCopy(full);
    const common::Status status = detector_.Insert(kf);
    if (!status.ok()) {
      DSLAM_LOG(WARNING, kModule) << "restored keyframe " << kf->id.ToString()
                                  << " not inserted: " << status.message();
      continue;
    }
    poses_[kf->id] = kf->map_from_kf;
    planner_.OnKeyframe(kf->id);
    planner_.SetNodeSize(common::MapOwner(kf->id.node),
                         ++keyframes_per_node_[common::MapOwner(kf->id.node)]);
  }
  // Which sub-maps were joined to their node's map (pose-graph edges between them), so that
  // their overlaps count again; then the planner's order (CommandPlanner::RestoreOverlap):
  // evidence, merges, their commands, then the pairs sent.
  for (const auto& graph : state.pose_graphs) planner_.OnPoseGraph(*graph);
  for (const DetectedOverlap& o : state.overlaps) planner_.RestoreOverlap(o);
  for (const auto& [a, b] : state.merges) planner_.RestoreMerged(a, b);
  for (const auto& [to, command] : state.merge_commands) planner_.RestoreIssuedMerge(to, command);
  for (size_t i = 0; i < state.loops.size(); ++i)
    planner_.RestoreLoop(state.loops[i].first, state.loops[i].second,
                         i < state.loop_inliers.size() ? state.loop_inliers[i] : 0);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    for (const auto& [a, b] : state.merges) merged_pairs_.insert({std::min(a, b), std::max(a, b)});
  }
  PublishStats();  // the status shows the restored fusion graph before the first keyframe
}

std::set<std::pair<uint32_t, uint32_t>> OverlapModule::merged_pairs() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return merged_pairs_;
}

void OverlapModule::Start() {
  thread_ = std::thread([this] { Run(); });
}

void OverlapModule::Stop() {
  {
    std::lock_guard<std::mutex> lock(inbox_mutex_);
    closed_ = true;
  }
  inbox_cv_.notify_all();
  control_not_full_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void OverlapModule::NoteArrival(common::KeyframeId id, Clock::time_point at) {
  std::lock_guard<std::mutex> lock(arrivals_mutex_);
  arrivals_.emplace(id, at);  // a resent keyframe keeps its first arrival
}

common::KeyframePtr OverlapModule::MatchingCopy(const common::KeyframePtr& full) {
  if (!full || (full->image.empty() && full->inv_depth.empty())) return full;
  auto slim = std::make_shared<common::Keyframe>();
  slim->id = full->id;
  slim->timestamp_s = full->timestamp_s;
  slim->map_from_kf = full->map_from_kf;
  slim->camera = full->camera;
  slim->features = full->features;
  slim->descriptor_type = full->descriptor_type;
  slim->descriptors = full->descriptors;  // shared, not copied
  if (full->inv_depth.empty() || full->features.empty()) return slim;
  std::vector<double> sigma(full->features.size());
  for (size_t i = 0; i < sigma.size(); ++i)
    sigma[i] = common::FeatureDepthSigma(*full, static_cast<int>(i));
  for (int factor : {8, 4, 2}) {
    const int cols = (full->inv_depth.cols + factor - 1) / factor;
    const int rows = (full->inv_depth.rows + factor - 1) / factor;
    cv::Mat d = cv::Mat::zeros(rows, cols, CV_32FC1), v = cv::Mat::zeros(rows, cols, CV_32FC1);
    const double sx =
        full->camera.width > 0 ? static_cast<double>(cols) / full->camera.width : 1.0 / factor;
    const double sy =
        full->camera.height > 0 ? static_cast<double>(rows) / full->camera.height : 1.0 / factor;
    for (size_t i = 0; i < sigma.size(); ++i) {
      const common::Feature& f = full->features[i];
      const double z = f.point_in_kf.z();
      if (!(sigma[i] > 0) || !(z > 0)) continue;
      const int u = static_cast<int>(std::lround(f.px.x() * sx)),
                w = static_cast<int>(std::lround(f.px.y() * sy));
      if (u < 0 || w < 0 || u >= cols || w >= rows) continue;
      d.at<float>(w, u) = static_cast<float>(1.0 / z);
      v.at<float>(w, u) = static_cast<float>(std::pow(sigma[i] / (z * z), 2));
    }
    slim->inv_depth = d;
    slim->variance = v;
    bool same = true;
    for (size_t i = 0; i < sigma.size() && same; ++i)
      same = std::abs(common::FeatureDepthSigma(*slim, static_cast<int>(i)) - sigma[i]) <=
             1e-4 * sigma[i] + 1e-12;
    if (same) return slim;
  }
  slim->inv_depth = full->inv_depth;  // no decimation reproduces every sigma: keep them
  slim->variance = full->variance;
  return slim;
}

void OverlapModule::OnKeyframe(const common::KeyframePtr& full) {
  const common::KeyframePtr keyframe = MatchingCopy(full);
  Query query{keyframe, Clock::now()};
  {
    std::lock_guard<std::mutex> lock(arrivals_mutex_);
    if (auto it = arrivals_.find(keyframe->id); it != arrivals_.end()) {
      query.arrived = it->second;
      arrivals_.erase(it);
    }
  }
  {
    std::lock_guard<std::mutex> lock(inbox_mutex_);
    if (closed_) return;
    auto& queue = pending_[common::MapOwner(keyframe->id.node)];
    queue.push_back(std::move(query));
    ++pending_total_;
    if (options_.pending_per_node > 0 && queue.size() > options_.pending_per_node) {
      queue.front().shed = true;  // the oldest: its decision is the stalest
      shed_.push_back(std::move(queue.front()));
      queue.pop_front();
      --pending_total_;
    }
    pending_max_ = std::max(pending_max_, pending_total_);
  }
  inbox_cv_.notify_one();
}

void OverlapModule::Push(Item item) {
  {
    std::unique_lock<std::mutex> lock(inbox_mutex_);
    if (auto* graph = std::get_if<std::shared_ptr<const common::PoseGraph>>(&item)) {
      // A newer pose graph of a node replaces the one still waiting (it supersedes it).
      for (Item& queued : control_) {
        auto* old = std::get_if<std::shared_ptr<const common::PoseGraph>>(&queued);
        if (old && (*old)->node == (*graph)->node && (*old)->revision <= (*graph)->revision) {
          queued = std::move(item);
          return;
        }
      }
    }
    control_not_full_.wait(lock,
                           [&] { return closed_ || control_.size() < options_.queue_capacity; });
    if (closed_) return;
    control_.push_back(std::move(item));
  }
  inbox_cv_.notify_one();
}

std::optional<OverlapModule::Item> OverlapModule::Pop() {
  std::unique_lock<std::mutex> lock(inbox_mutex_);
  inbox_cv_.wait(
      lock, [&] { return closed_ || !control_.empty() || !shed_.empty() || pending_total_ > 0; });
  if (!control_.empty()) {
    Item item = std::move(control_.front());
    control_.pop_front();
    control_not_full_.notify_one();
    return item;
  }
  if (!shed_.empty()) {
    Item item = std::move(shed_.front());
    shed_.pop_front();
    return item;
  }
  if (pending_total_ == 0) return std::nullopt;  // closed and drained
  // Round-robin: the first node after the last one served that has a query waiting.
  auto it = pending_.upper_bound(last_served_);
  for (size_t n = 0; n <= pending_.size(); ++n, ++it) {
    if (it == pending_.end()) it = pending_.begin();
    if (!it->second.empty()) break;
  }
  CHECK(it != pending_.end() && !it->second.empty()) << "pending count out of step with the queues";
  last_served_ = it->first;
  Query query = std::move(it->second.front());
  it->second.pop_front();
  --pending_total_;
  if (options_.max_wait_ms > 0 &&
      std::chrono::duration<double, std::milli>(Clock::now() - query.arrived).count() >
          options_.max_wait_ms)
    query.shed = query.stale = true;
  return Item(std::move(query));
}

void OverlapModule::OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) {
  Push(graph);
}

void OverlapModule::SetNodeAddress(uint32_t node, const std::string& address) {
  Push(Address{node, address});
}

void OverlapModule::Run() {
  while (auto item = Pop()) {
    if (auto* query = std::get_if<Query>(&*item)) {
      if (query->shed)
        InsertShed(*query);
      else
        HandleKeyframe(*query);
    } else if (auto* graph = std::get_if<std::shared_ptr<const common::PoseGraph>>(&*item)) {
      for (const auto& v : (*graph)->vertices) poses_[v.id] = v.map_from_kf;
      planner_.OnPoseGraph(**graph);
      // A better pose graph can make a pending merge computable.
      Send(planner_.OnOverlaps({}, [this](common::KeyframeId id) { return PoseOf(id); }));
      PublishStats();
    } else if (auto* address = std::get_if<Address>(&*item)) {
      Send(planner_.SetNodeAddress(address->node, address->address));
    }
  }
}

std::optional<common::Sim3d> OverlapModule::PoseOf(common::KeyframeId id) const {
  auto it = poses_.find(id);
  if (it == poses_.end()) return std::nullopt;
  return it->second;
}

void OverlapModule::HandleKeyframe(const Query& query) {
  const common::KeyframePtr& kf = query.keyframe;
  const auto start = Clock::now();
  poses_[kf->id] = kf->map_from_kf;
  planner_.SetNodeSize(common::MapOwner(kf->id.node),
                       ++keyframes_per_node_[common::MapOwner(kf->id.node)]);
  planner_.OnKeyframe(kf->id);
  auto overlaps = detector_.Process(kf);
  if (!overlaps.ok()) {
    DSLAM_LOG(WARNING, kModule) << "keyframe " << kf->id.ToString()
                                << " not matched: " << overlaps.message();
    return;
  }
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  DSLAM_VLOG(1, kModule) << "keyframe " << kf->id.ToString() << ": " << overlaps->size()
                         << " overlaps in " << ms << " ms";
  if (journal_ && !overlaps->empty()) journal_(*overlaps);
  Send(planner_.OnOverlaps(*overlaps, [this](common::KeyframeId id) { return PoseOf(id); }));
  const double decision_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - query.arrived).count();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    match_ms_.push_back(ms);
    decision_ms_.push_back(decision_ms);
  }
  PublishStats();
}

// A shed query: the keyframe still joins its node's database (and the poses), so the
// other nodes' later keyframes can find it; only its own query is skipped.
void OverlapModule::InsertShed(const Query& query) {
  const common::KeyframePtr& kf = query.keyframe;
  const uint32_t node = common::MapOwner(kf->id.node);
  poses_[kf->id] = kf->map_from_kf;
  planner_.SetNodeSize(node, ++keyframes_per_node_[node]);
  planner_.OnKeyframe(kf->id);
  const common::Status inserted = detector_.Insert(kf);
  if (!inserted.ok())
    DSLAM_LOG(WARNING, kModule) << "shed keyframe " << kf->id.ToString()
                                << " not inserted: " << inserted.message();
  uint64_t node_shed = 0, total = 0;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    node_shed = ++stats_.shed_per_node[node];
    total = ++stats_.shed;
  }
  const double waited_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - query.arrived).count();
  // Every shed of a node's first ten, then every hundredth: overload is loud, not a flood.
  if (node_shed <= 10 || node_shed % 100 == 0) {
    DSLAM_LOG(WARNING, kModule) << "node " << node << " is sending faster than matching keeps up: "
                                << "overlap query of keyframe " << kf->id.ToString()
                                << " shed after " << waited_ms << " ms ("
                                << (query.stale
                                        ? "waited beyond " + std::to_string(options_.max_wait_ms) +
                                              " ms"
                                        : "more than " + std::to_string(options_.pending_per_node) +
                                              " pending for the node")
                                << "); inserted unmatched; " << node_shed << " shed for node "
                                << node << ", " << total << " in all";
    if (log_)
      log_->Write("queries_shed", JsonObject()
                                      .Add("node", node)
                                      .Add("keyframe", kf->id.ToString())
                                      .Add("waited_ms", waited_ms)
                                      .Add("reason", query.stale ? "waited too long" : "queue full")
                                      .Add("node_shed", static_cast<int64_t>(node_shed))
                                      .Add("shed", static_cast<int64_t>(total)));
  }
  PublishStats();
}

// Cheap (no sorting): percentiles are computed by stats(), on the reader's thread.
void OverlapModule::PublishStats() {
  const FusionGraph& graph = planner_.graph();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.keyframes = match_ms_.size();
  stats_.edges.clear();
  for (const auto& [a, b] : graph.Edges())
    stats_.edges.push_back({a, b, graph.Weight(a, b), graph.Joined(a, b), planner_.MergeMovedDeg(a, b).value_or(-1)});
  stats_.loop_closures = planner_.loops_issued();
  stats_.inter_map_edges = planner_.inter_map_issued();
  stats_.merges = planner_.merges_issued();
}

void OverlapModule::Send(const std::vector<OutgoingCommand>& commands) {
  for (const auto& c : commands) {
    common::Status status;
    if (const auto* lc = std::get_if<common::LoopClosureCommand>(&c.command))
      status = channel_->SendLoopClosure(c.to_node, *lc);
    else {
      const auto& merge = std::get<common::MergeCommand>(c.command);
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        merged_pairs_.insert(
            {std::min(c.to_node, merge.peer_node), std::max(c.to_node, merge.peer_node)});
      }
      status = channel_->SendMerge(c.to_node, merge);
    }
    if (!status.ok())
      DSLAM_LOG(WARNING, kModule) << "command to node " << c.to_node
                                  << " not delivered: " << status.message();
  }
}

OverlapModuleStats OverlapModule::stats() const {
  OverlapModuleStats out;
  std::vector<double> match, decision;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    out = stats_;
    match = match_ms_;
    decision = decision_ms_;
  }
  {
    std::lock_guard<std::mutex> lock(inbox_mutex_);
    out.pending = pending_total_;
    out.pending_max = pending_max_;
  }
  out.match_ms_median = common::Percentile(match, 0.5);
  out.match_ms_p95 = common::Percentile(match, 0.95);
  out.match_ms_max = match.empty() ? 0 : *std::max_element(match.begin(), match.end());
  out.decision_ms_median = common::Percentile(decision, 0.5);
  out.decision_ms_p95 = common::Percentile(decision, 0.95);
  out.decision_ms_max = decision.empty() ? 0 : *std::max_element(decision.begin(), decision.end());
  constexpr size_t kRecent = 200;
  if (decision.size() > kRecent) decision.erase(decision.begin(), decision.end() - kRecent);
  out.decision_ms_recent_p95 = common::Percentile(decision, 0.95);
  return out;
}

}  // namespace dslam::mnode
