// The mnode's map-overlap module: a KeyframeSink with its own thread and bounded queue.
// Each keyframe is matched against every node's database (OverlapDetector, M workers), the
// overlaps become loop-closure commands or fusion-graph edges (CommandPlanner), and the
// commands go out through the CommandChannel. Pose graphs keep the keyframe poses current,
// so a merge's relative Sim(3) uses the latest optimised poses.
//
// Fleet scale (docs/backend.md, "Fleet scale"): keyframes wait in one bounded queue per
// node, served round-robin, so a fast node cannot starve the others. When a node's queue is
// full its oldest pending query is shed: that keyframe goes into its node's database
// unmatched (later keyframes of every other node can still find it), with a WARNING line,
// a "queries_shed" event and the count in the status; with max_wait_ms a query that waited
// longer than that when its turn comes is shed alike. Decision latency = time from the
// keyframe's arrival on the io thread (NoteArrival) to the end of its overlap decision.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <variant>

#include "mnode/command_channel.h"
#include "mnode/commands/command_planner.h"
#include "mnode/commands/event_log.h"
#include "mnode/input/keyframe_sink.h"
#include "mnode/overlap_detection/overlap_detector.h"
#include "mnode/state/state_store.h"

namespace dslam::mnode {

struct OverlapModuleOptions {
  OverlapDetectorOptions detector;
  FusionGraphOptions fusion;
  size_t queue_capacity = 512;  // pose graphs and addresses waiting (blocking beyond)
  // Keyframe queries waiting per node; beyond it the oldest is shed (0 = unbounded).
  size_t pending_per_node = 8;
  // A query that waited longer than this when its turn comes is shed too: its decision
  // would be stale (0 = no age limit).
  double max_wait_ms = 0;
};

struct OverlapModuleStats {
  uint64_t keyframes = 0;  // matched (decided)
  double match_ms_median = 0, match_ms_p95 = 0, match_ms_max = 0;
  // Arrival -> decision, over every decided keyframe, and p95 over the last 200.
  double decision_ms_median = 0, decision_ms_p95 = 0, decision_ms_max = 0;
  double decision_ms_recent_p95 = 0;
  uint64_t shed = 0;         // queries shed (keyframes inserted unmatched)
  uint64_t pending = 0;      // keyframe queries waiting now
  uint64_t pending_max = 0;  // most ever waiting at once
  std::map<uint32_t, uint64_t> shed_per_node;
  int loop_closures = 0, merges = 0;
  int inter_map_edges = 0;  // verified pairs between merged maps, sent to both nodes
  struct Edge {
    uint32_t a = 0, b = 0;  // a < b
    int weight = 0;         // c_ab
    bool joined = false;    // same merged group
    double moved_deg = -1;  // the merge's latest refit against its decision; -1: none yet
  };
  std::vector<Edge> edges;  // the fusion graph's edges
};

class OverlapModule : public KeyframeSink {
 public:
  // `channel` and `log` must outlive the module.
  OverlapModule(OverlapModuleOptions options, CommandChannel* channel, EventLog* log);
  ~OverlapModule() override;

  // Before Start: state persisted before a restart (mnode/state/). Keyframes go into the
  // databases without matching, poses are taken from them, the overlaps found between nodes
  // go back into the fusion graph, and the decisions already made are never made again; the
  // merge commands sent are delivered again to a node that connects (it may have restarted).
  void Restore(const PersistedState& state);
  // Before Start: where the overlaps found between nodes are kept before the planner takes
  // them (StateStore::RecordOverlaps; called on the module's thread).
  void SetOverlapJournal(std::function<void(const std::vector<DetectedOverlap>&)> journal) {
    journal_ = std::move(journal);
  }
  void Start();
  void Stop();  // processes what is queued, then joins

  // Any thread (the App's io threads): when a keyframe's message arrived. Without it the
  // decision latency starts at OnKeyframe.
  void NoteArrival(common::KeyframeId id, std::chrono::steady_clock::time_point at);
  void OnKeyframe(const common::KeyframePtr& keyframe) override;
  void OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) override;
  void OnNodeConnected(uint32_t node) override {}
  // Where a node accepts peer-to-peer merge connections (from its handshake).
  void SetNodeAddress(uint32_t node, const std::string& address);

  // What matching keeps of a keyframe: everything but the image, and instead of the dense
  // inverse depth and variance a decimated pair that holds each feature's own depth and
  // variance, so FeatureDepthSigma gives exactly what it gives on the full maps (checked;
  // the full maps are kept where no decimation reproduces it). About 1/8 of the memory.
  static common::KeyframePtr MatchingCopy(const common::KeyframePtr& keyframe);

  OverlapModuleStats stats() const;
  // Node pairs merged so far (restored ones included), (min, max).
  std::set<std::pair<uint32_t, uint32_t>> merged_pairs() const;

 private:
  struct Address {
    uint32_t node;
    std::string address;
  };
  using Clock = std::chrono::steady_clock;
  struct Query {
    common::KeyframePtr keyframe;
    Clock::time_point arrived;
    bool shed = false;   // insert without matching
    bool stale = false;  // shed for waiting beyond max_wait_ms (else: its node's queue was full)
  };
  using Item = std::variant<Query, std::shared_ptr<const common::PoseGraph>, Address>;
  // The module's inbox: control items (pose graphs, addresses) first, then shed keyframes,
  // then one pending query per node in turn. Blocks; nullopt once closed and empty.
  std::optional<Item> Pop();
  void Push(Item item);
  void Run();
  void HandleKeyframe(const Query& query);
  void InsertShed(const Query& query);
  void Send(const std::vector<OutgoingCommand>& commands);
  void PublishStats();
  std::optional<common::Sim3d> PoseOf(common::KeyframeId id) const;

  OverlapModuleOptions options_;
  CommandChannel* channel_;
  EventLog* log_;
  mutable std::mutex inbox_mutex_;
  std::condition_variable inbox_cv_;  // something to pop, or closed
  std::condition_variable control_not_full_;
  // All guarded by inbox_mutex_ (writers: OnKeyframe/OnPoseGraph/SetNodeAddress callers;
  // reader: the module thread).
  std::deque<Item> control_;
  std::deque<Query> shed_;
  std::map<uint32_t, std::deque<Query>> pending_;  // per node (MapOwner)
  uint32_t last_served_ = 0;                       // round-robin position
  size_t pending_total_ = 0, pending_max_ = 0;
  bool closed_ = false;
  std::mutex arrivals_mutex_;
  std::map<common::KeyframeId, Clock::time_point> arrivals_;  // guarded by arrivals_mutex_
  std::thread thread_;
  // Owned by the module thread:
  OverlapDetector detector_;
  CommandPlanner planner_;
  std::function<void(const std::vector<DetectedOverlap>&)> journal_;  // set before Start
  std::map<common::KeyframeId, common::Sim3d> poses_;  // latest map_from_kf per keyframe
  std::map<uint32_t, int> keyframes_per_node_;
  mutable std::mutex stats_mutex_;
  OverlapModuleStats stats_;  // guarded by stats_mutex_; percentiles filled in by stats()
  std::vector<double> match_ms_, decision_ms_;            // guarded by stats_mutex_
  std::set<std::pair<uint32_t, uint32_t>> merged_pairs_;  // guarded by stats_mutex_
};

}  // namespace dslam::mnode
