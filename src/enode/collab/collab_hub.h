// The enode's collaboration thread: everything between the local SLAM pipeline and the
// other nodes. It receives the node's own finished keyframes and optimised pose graphs
// (from the optimisation thread) and the network's events (CollabLink), streams the map to
// the mnode and merged peers, places AR objects (scripted ones on keyframes, the AR window's
// on the surface clicked) and sends them to peers, joins peers' maps on
// merge commands and keeps them current by optimising the joined pose graph with the own
// keyframes held fixed (the own map is authoritative; peers are fitted to it through the
// merge correspondences). Loop-closure commands go back to the optimisation thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <functional>
#include <memory>
#include <thread>
#include <variant>

#include "common/concurrency/bounded_queue.h"
#include "enode/ar/ar_edit.h"
#include "enode/ar/ar_script.h"
#include "enode/collab/collab_link.h"
#include "enode/collab/collab_state.h"
#include "enode/collab/map_update.h"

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
  using LoopEdgeSink = std::function<void(const common::PoseGraphEdge&)>;

  CollabHub(CollabHubOptions options, LoopEdgeSink loop_edges);
  ~CollabHub();

  common::Status Start();
  // From the optimisation thread.
  void OnOwnKeyframe(std::shared_ptr<const common::Keyframe> keyframe);
  void OnOwnGraph(const common::PoseGraph& graph);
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
  // After Finish(): the whole map as the last update showed it (reason kFinal).
  MapUpdate FinalMap() const;

 private:
  struct OwnKeyframe {
    std::shared_ptr<const common::Keyframe> keyframe;
  };
  struct OwnGraph {
    common::PoseGraph graph;
  };
  struct ArEditItem {
    ArEdit edit;
    ArEditReply reply;
  };
  using Item = std::variant<OwnKeyframe, OwnGraph, ArEditItem, CollabEvent>;
  void Run();
  void Handle(Item& item);
  // A loop closure from the mnode between two own keyframes, refined by direct alignment.
  void RefineLoopEdge(common::PoseGraphEdge* edge) const;
  void PlaceScripted(const common::Keyframe& kf);
  ArEditResult ApplyArEdit(const ArEdit& edit);
  // Gives a newly placed object its id (owner node in the high 32 bits), owner and colour,
  // keeps it and sends it to peers: one path for scripted and interactive placement.
  const common::VirtualObject& AddOwnObject(common::VirtualObject object);
  // Own objects and every peer object known.
  std::vector<common::VirtualObject> AllObjects() const;
  void OptimiseJoined();
  void NotifyLinger();
  common::MapTransfer Snapshot() const;
  MapUpdate MakeMapUpdate(MapUpdate::Reason reason) const;
  void NotifyMap(MapUpdate::Reason reason);

  CollabHubOptions options_;
  LoopEdgeSink loop_edges_;
  common::BoundedQueue<Item> queue_;
  std::unique_ptr<CollabLink> link_;
  std::thread thread_;
  std::atomic<int64_t> last_event_ns_{0};
  std::atomic<bool> end_linger_{false};
  std::mutex linger_mutex_;               // with linger_cv_: Linger() waits for events
  std::condition_variable linger_cv_;
  // Owned by the hub thread (read by the accessors only after Finish):
  CollabState state_;
  common::PoseGraph own_graph_;
  std::map<common::KeyframeId, std::shared_ptr<const common::Keyframe>> own_keyframes_;
  std::vector<common::VirtualObject> own_objects_;
  size_t next_script_ = 0;
  double first_timestamp_s_ = -1;
  std::atomic<int> maps_received_{0};
  std::atomic<int> merges_{0};
};

}  // namespace dslam::enode
