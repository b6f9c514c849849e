// The enode's collaboration thread: everything between the local SLAM pipeline and the
// other nodes. It receives the node's own finished keyframes and optimised pose graphs
// (snapshots from the optimisation thread, never written here) and the network's events
// (CollabLink), streams the map to the mnode and merged peers, places AR objects (scripted
// ones on keyframes, the AR window's on the surface clicked) and sends them to peers, and
// joins peers' maps on merge commands (JoinedMap, through CollabState). It optimises no
// graph: the mnode's loop closures and the peers' part of the joined graph go to the
// optimisation thread's queue, which solves the joined graph with the own keyframes held
// fixed (the own map is authoritative; peers are fitted to it through the merge
// correspondences) and sends the peers' poses back here.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <functional>
#include <memory>
#include <thread>
#include <variant>

#include "common/concurrency/bounded_queue.h"
#include "enode/ar/ar_edit.h"
#include "enode/ar/ar_script.h"
#include "enode/ar/object_store.h"
#include "enode/collab/collab_link.h"
#include "enode/collab/collab_state.h"
#include "enode/collab/map_update.h"
#include "enode/pipeline/messages.h"

namespace dslam::enode {

struct CollabHubOptions {
  uint32_t node_id = 0;
  CollabLinkOptions link;              // link.mnode empty = standalone (no network at all)
  std::vector<ArCommand> ar_script;    // objects to place (times relative to the first frame)
  double linger_s = 0;                 // after the replay: wait this long for merges to finish
  // Called on the hub thread after every change of the map (viewer, snapshots); must not
  // block for long.
  MapListener on_map_update;
};

class CollabHub {
 public:
  // `optimiser`: the optimisation thread's queue, which takes the mnode's loop closures and
  // the peers' part of the joined graph (never blocking this thread: what does not fit
  // waits here). Null: nothing is optimised (a hub without a pipeline, in tests).
  CollabHub(CollabHubOptions options, common::BoundedQueue<OptimisationInput>* optimiser);
  ~CollabHub();

  common::Status Start();
  // From the optimisation thread (and, for a loaded map, from the app before the pipeline
  // starts): an own keyframe once it is in the pose graph, the graph after an optimisation,
  // the merged peers' keyframe poses after a solve of the joined graph.
  void OnOwnKeyframe(std::shared_ptr<const common::Keyframe> keyframe);
  void OnOwnGraph(std::shared_ptr<const common::PoseGraph> graph);
  void OnOwnGraph(const common::PoseGraph& graph) {
    OnOwnGraph(std::make_shared<const common::PoseGraph>(graph));
  }
  void OnPeerPoses(std::vector<common::PoseGraphVertex> poses);
  // From the AR window (any thread; never blocks): place, remove or resize an own object.
  // `reply` gets the outcome on the hub thread, after the map observers have been told.
  void OnArEdit(ArEdit edit, ArEditReply reply);
  // After the replay: waits (up to options.linger_s) for merges to complete while the
  // pipeline's optimisation thread still takes loop edges.
  void Linger();
  // Any thread: Linger() returns now, and at once if called later (a stop signal).
  void EndLinger();
  // Processes what is queued, stops the thread and the network.
  void Finish();

  // After Finish(): the peers' keyframes in our frame and every object known.
  std::vector<JoinedKeyframePose> PeerKeyframePoses() const;
  std::vector<common::VirtualObject> Objects() const;
  CollabStats link_stats() const;
  int merges() const;
  int inter_map_edges() const { return static_cast<int>(state_.joined().NumInterMapEdges()); }
  // After Finish(): the whole map as the last update showed it (reason kFinal).
  MapUpdate FinalMap() const;
  // After Finish(): how far the joined graph moved each merge since its decision
  // (JoinedMap::MergeMovement), by peer.
  struct MergeMoved {
    uint32_t peer = 0;
    int keyframes = 0;
    double translation = 0, rotation_deg = 0;
  };
  std::vector<MergeMoved> MergeMovements() const;

 private:
  struct OwnKeyframe {
    std::shared_ptr<const common::Keyframe> keyframe;
  };
  struct OwnGraph {
    std::shared_ptr<const common::PoseGraph> graph;
  };
  struct PeerPoses {
    std::vector<common::PoseGraphVertex> vertices;
  };
  struct ArEditItem {
    ArEdit edit;
    ArEditReply reply;
  };
  using Item = std::variant<OwnKeyframe, OwnGraph, PeerPoses, ArEditItem, CollabEvent>;
  void Run();
  void Handle(Item& item);
  void HandleEvent(const CollabEvent& event);
  // Queues `input` for the optimisation thread; a PeerGraph replaces one still waiting.
  void ToOptimiser(OptimisationInput input);
  // Hands what waits to the optimisation thread, as much as its queue takes.
  void FlushToOptimiser();
  void PlaceScripted(const common::Keyframe& kf);
  ArEditResult ApplyArEdit(const ArEdit& edit);
  // Keeps a newly placed object (the store gives it its id, owner and colour) and sends it
  // to peers: one path for scripted and interactive placement.
  const common::VirtualObject& AddOwnObject(common::VirtualObject object);
  // Own objects and every peer object known.
  std::vector<common::VirtualObject> AllObjects() const;
  void NotifyLinger();
  void ReportMergeMovement();
  common::MapTransfer Snapshot() const;
  MapUpdate MakeMapUpdate(MapUpdate::Reason reason) const;
  void NotifyMap(MapUpdate::Reason reason);

  CollabHubOptions options_;
  common::BoundedQueue<OptimisationInput>* optimiser_;
  common::BoundedQueue<Item> queue_;
  std::unique_ptr<CollabLink> link_;
  std::thread thread_;
  std::atomic<int64_t> last_event_ns_{0};
  std::atomic<bool> end_linger_{false};
  std::mutex linger_mutex_;               // with linger_cv_: Linger() waits for events
  std::condition_variable linger_cv_;
  // Owned by the hub thread (read by the accessors only after Finish):
  CollabState state_;
  std::shared_ptr<const common::PoseGraph> own_graph_;  // the optimisation thread's latest
  std::deque<OptimisationInput> to_optimiser_;         // not taken by its queue yet
  std::map<common::KeyframeId, std::shared_ptr<const common::Keyframe>> own_keyframes_;
  ArObjectStore objects_;  // own objects
  std::map<uint32_t, MergeMoved> merge_moved_;
  size_t next_script_ = 0;
  double first_timestamp_s_ = -1;
  std::atomic<int> maps_received_{0};
  std::atomic<int> merges_{0};
};

}  // namespace dslam::enode
