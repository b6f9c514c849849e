// The mnode's input stream: messages from the network (io threads) go through one bounded
// queue to this module's thread, which stores keyframes and pose graphs per node, logs
// them, and hands them to the KeyframeSinks. Submit() never blocks an io thread: when the
// queue is full the keyframe is dropped with a WARNING line (the App then closes that
// node's link so its outbox resends). Duplicates (a keyframe id already stored, a pose
// graph revision not newer than the stored one: resent after a reconnect or an mnode
// restart) are logged and skipped. After a message is handled (stored, persisted by the
// sinks) the ack sink is told, so the mnode acknowledges only what it will not lose.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "common/concurrency/bounded_queue.h"
#include "common/wire/messages.h"
#include "mnode/input/keyframe_sink.h"
#include "mnode/input/keyframe_store.h"

namespace dslam::mnode {

class InputModule {
 public:
  // `store` and the sinks must outlive the module.
  InputModule(KeyframeStore* store, std::vector<KeyframeSink*> sinks, size_t queue_capacity = 256);
  ~InputModule();

  void Start();
  // (node, session, sequence) of every handled keyframe / pose graph, on the module thread.
  using AckSink = std::function<void(uint32_t, uint64_t, uint64_t)>;
  void SetAckSink(AckSink sink) { ack_sink_ = std::move(sink); }  // before Start
  // What the store keeps of a keyframe (default: all of it; the sinks always get all of it).
  // The App keeps only what matching needs (OverlapModule::MatchingCopy): a fleet's images
  // and dense depth maps would otherwise stay in memory for good.
  using StoreFilter = std::function<common::KeyframePtr(const common::KeyframePtr&)>;
  void SetStoreFilter(StoreFilter filter) { store_filter_ = std::move(filter); }  // before Start
  // From io threads. Returns false when the message was dropped (queue full or closed).
  bool Submit(uint32_t node, common::Message message, uint64_t sequence = 0,
              uint64_t session = 0);
  void NodeConnected(uint32_t node);
  void NodeDisconnected(uint32_t node);
  // Closes the queue, processes what is left and joins the thread.
  void Stop();

  uint64_t dropped() const { return dropped_.load(); }
  uint64_t duplicates() const { return duplicates_.load(); }

 private:
  struct Item {
    enum class Kind { kKeyframe, kPoseGraph, kConnected, kDisconnected } kind;
    uint32_t node = 0;
    common::KeyframePtr keyframe;
    std::shared_ptr<const common::PoseGraph> pose_graph;
    uint64_t sequence = 0;
    uint64_t session = 0;
  };
  void Run();
  void Handle(const Item& item);
  bool Push(Item item, const char* what);

  KeyframeStore* const store_;
  const std::vector<KeyframeSink*> sinks_;
  common::BoundedQueue<Item> queue_;
  std::thread thread_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> duplicates_{0};
  AckSink ack_sink_;
  StoreFilter store_filter_;
};

}  // namespace dslam::mnode
