// The mnode's map-overlap module: a KeyframeSink with its own thread and bounded queue.
// Each keyframe is matched against every node's database (OverlapDetector, M workers), the
// overlaps become loop-closure commands or fusion-graph edges (CommandPlanner), and the
// commands go out through the CommandChannel. Pose graphs keep the keyframe poses current,
// so a merge's relative Sim(3) uses the latest optimised poses.
#pragma once

#include <atomic>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <variant>

#include "common/concurrency/bounded_queue.h"
#include "mnode/command_channel.h"
#include "mnode/commands/command_planner.h"
#include "mnode/commands/event_log.h"
#include "mnode/input/keyframe_sink.h"
#include "mnode/overlap_detection/overlap_detector.h"

namespace dslam::mnode {

struct OverlapModuleOptions {
  OverlapDetectorOptions detector;
  FusionGraphOptions fusion;
  size_t queue_capacity = 512;
};

struct OverlapModuleStats {
  uint64_t keyframes = 0;
  double match_ms_median = 0, match_ms_p95 = 0, match_ms_max = 0;
  int loop_closures = 0, merges = 0;
  struct Edge {
    uint32_t a = 0, b = 0;  // a < b
    int weight = 0;         // c_ab
    bool joined = false;    // same merged group
  };
  std::vector<Edge> edges;  // the fusion graph's edges
};

class OverlapModule : public KeyframeSink {
 public:
  // `channel` and `log` must outlive the module.
  OverlapModule(OverlapModuleOptions options, CommandChannel* channel, EventLog* log);
  ~OverlapModule() override;

  // Before Start: state persisted before a restart (mnode/state/). Keyframes go into the
  // databases without matching, poses are taken from them, and the decisions already made
  // are never made again; the merge commands sent are delivered again to a node that
  // connects (it may have restarted).
  void Restore(const std::vector<common::KeyframePtr>& keyframes,
               const std::vector<std::pair<uint32_t, uint32_t>>& merged,
               const std::vector<std::pair<common::KeyframeId, common::KeyframeId>>& loops,
               const std::vector<std::pair<uint32_t, common::MergeCommand>>& merge_commands = {});
  void Start();
  void Stop();  // processes what is queued, then joins

  void OnKeyframe(const common::KeyframePtr& keyframe) override;
  void OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) override;
  void OnNodeConnected(uint32_t node) override {}
  // Where a node accepts peer-to-peer merge connections (from its handshake).
  void SetNodeAddress(uint32_t node, const std::string& address);

  OverlapModuleStats stats() const;
  // Node pairs merged so far (restored ones included), (min, max).
  std::set<std::pair<uint32_t, uint32_t>> merged_pairs() const;

 private:
  struct Address {
    uint32_t node;
    std::string address;
  };
  using Item = std::variant<common::KeyframePtr, std::shared_ptr<const common::PoseGraph>, Address>;
  void Run();
  void HandleKeyframe(const common::KeyframePtr& kf);
  void Send(const std::vector<OutgoingCommand>& commands);
  void PublishStats();
  std::optional<common::Sim3d> PoseOf(common::KeyframeId id) const;

  OverlapModuleOptions options_;
  CommandChannel* channel_;
  EventLog* log_;
  common::BoundedQueue<Item> queue_;
  std::thread thread_;
  // Owned by the module thread:
  OverlapDetector detector_;
  CommandPlanner planner_;
  std::map<common::KeyframeId, common::Sim3d> poses_;  // latest map_from_kf per keyframe
  std::map<uint32_t, int> keyframes_per_node_;
  std::vector<double> match_ms_;
  mutable std::mutex stats_mutex_;
  OverlapModuleStats stats_;  // guarded by stats_mutex_
  std::set<std::pair<uint32_t, uint32_t>> merged_pairs_;  // guarded by stats_mutex_
};

}  // namespace dslam::mnode
