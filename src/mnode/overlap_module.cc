#include "mnode/overlap_module.h"

#include <algorithm>
#include <chrono>

#include "common/core/logging.h"

namespace dslam::mnode {
namespace {
constexpr const char* kModule = "overlap";
}

OverlapModule::OverlapModule(OverlapModuleOptions options, CommandChannel* channel, EventLog* log)
    : options_(std::move(options)),
      channel_(channel),
      log_(log),
      queue_(options_.queue_capacity),
      detector_(options_.detector),
      planner_(options_.fusion, log) {
  planner_.SetTimestampLookup([this](common::KeyframeId id) -> std::optional<double> {
    const auto kf = detector_.Find(id);
    if (!kf) return std::nullopt;
    return kf->timestamp_s;
  });
}

OverlapModule::~OverlapModule() { Stop(); }

void OverlapModule::Restore(
    const std::vector<common::KeyframePtr>& keyframes,
    const std::vector<std::pair<uint32_t, uint32_t>>& merged,
    const std::vector<std::pair<common::KeyframeId, common::KeyframeId>>& loops,
    const std::vector<std::pair<uint32_t, common::MergeCommand>>& merge_commands) {
  CHECK(!thread_.joinable()) << "Restore before Start";
  for (const auto& kf : keyframes) {
    const common::Status status = detector_.Insert(kf);
    if (!status.ok()) {
      DSLAM_LOG(WARNING, kModule) << "restored keyframe " << kf->id.ToString()
                                  << " not inserted: " << status.message();
      continue;
    }
    poses_[kf->id] = kf->map_from_kf;
    planner_.OnKeyframe(kf->id);
    planner_.SetNodeSize(common::MapOwner(kf->id.node), ++keyframes_per_node_[common::MapOwner(kf->id.node)]);
  }
  for (const auto& [a, b] : merged) planner_.RestoreMerged(a, b);
  for (const auto& [a, b] : loops) planner_.RestoreLoop(a, b);
  for (const auto& [to, command] : merge_commands) planner_.RestoreIssuedMerge(to, command);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  for (const auto& [a, b] : merged) merged_pairs_.insert({std::min(a, b), std::max(a, b)});
}

std::set<std::pair<uint32_t, uint32_t>> OverlapModule::merged_pairs() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return merged_pairs_;
}

void OverlapModule::Start() { thread_ = std::thread([this] { Run(); }); }

void OverlapModule::Stop() {
  queue_.Close();
  if (thread_.joinable()) thread_.join();
}

void OverlapModule::OnKeyframe(const common::KeyframePtr& keyframe) {
  if (!queue_.Push(keyframe)) return;
}

void OverlapModule::OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) {
  queue_.Push(graph);
}

void OverlapModule::SetNodeAddress(uint32_t node, const std::string& address) {
  queue_.Push(Address{node, address});
}

void OverlapModule::Run() {
  while (auto item = queue_.Pop()) {
    if (auto* kf = std::get_if<common::KeyframePtr>(&*item)) {
      HandleKeyframe(*kf);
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

void OverlapModule::HandleKeyframe(const common::KeyframePtr& kf) {
  const auto start = std::chrono::steady_clock::now();
  poses_[kf->id] = kf->map_from_kf;
  planner_.SetNodeSize(common::MapOwner(kf->id.node), ++keyframes_per_node_[common::MapOwner(kf->id.node)]);
  planner_.OnKeyframe(kf->id);
  auto overlaps = detector_.Process(kf);
  if (!overlaps.ok()) {
    DSLAM_LOG(WARNING, kModule) << "keyframe " << kf->id.ToString() << " not matched: " << overlaps.message();
    return;
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  match_ms_.push_back(ms);
  DSLAM_VLOG(1, kModule) << "keyframe " << kf->id.ToString() << ": " << overlaps->size()
                         << " overlaps in " << ms << " ms";
  Send(planner_.OnOverlaps(*overlaps, [this](common::KeyframeId id) { return PoseOf(id); }));
  PublishStats();
}

void OverlapModule::PublishStats() {
  std::vector<double> sorted = match_ms_;
  std::sort(sorted.begin(), sorted.end());
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.keyframes = match_ms_.size();
  if (!sorted.empty()) {
    stats_.match_ms_median = sorted[sorted.size() / 2];
    stats_.match_ms_p95 = sorted[std::min(sorted.size() - 1, sorted.size() * 95 / 100)];
    stats_.match_ms_max = sorted.back();
  }
  const FusionGraph& graph = planner_.graph();
  stats_.edges.clear();
  for (const auto& [a, b] : graph.Edges())
    stats_.edges.push_back({a, b, graph.Weight(a, b), graph.Joined(a, b)});
  stats_.loop_closures = planner_.loops_issued();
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
        merged_pairs_.insert({std::min(c.to_node, merge.peer_node), std::max(c.to_node, merge.peer_node)});
      }
      status = channel_->SendMerge(c.to_node, merge);
    }
    if (!status.ok())
      DSLAM_LOG(WARNING, kModule) << "command to node " << c.to_node << " not delivered: " << status.message();
  }
}

OverlapModuleStats OverlapModule::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

}  // namespace dslam::mnode
