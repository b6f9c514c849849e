#include "mnode/input/input_module.h"

#include "common/core/logging.h"

namespace dslam::mnode {
namespace {
constexpr const char* kModule = "input";
}

InputModule::InputModule(KeyframeStore* store, std::vector<KeyframeSink*> sinks,
                         size_t queue_capacity)
    : store_(store), sinks_(std::move(sinks)), queue_(queue_capacity) {}

InputModule::~InputModule() { Stop(); }

void InputModule::Start() {
  CHECK(!thread_.joinable());
  thread_ = std::thread([this] { Run(); });
}

bool InputModule::Push(Item item, const char* what) {
  const uint32_t node = item.node;
  if (queue_.TryPush(std::move(item))) return true;
  dropped_++;
  DSLAM_LOG(WARNING, kModule) << "input queue full (" << queue_.capacity() << "): dropped "
                              << what << " of node " << node << " (" << dropped_.load()
                              << " dropped so far)";
  return false;
}

bool InputModule::Submit(uint32_t node, common::Message message, uint64_t sequence,
                         uint64_t session) {
  if (auto* keyframe = std::get_if<common::Keyframe>(&message)) {
    if (common::MapOwner(keyframe->id.node) != node) {
      DSLAM_LOG(WARNING, kModule) << "node " << node << " sent keyframe "
                                  << keyframe->id.ToString() << " of another node; ignored";
      return false;
    }
    Item item{Item::Kind::kKeyframe, node, nullptr, nullptr};
    item.keyframe = std::make_shared<const common::Keyframe>(std::move(*keyframe));
    item.sequence = sequence;
    item.session = session;
    return Push(std::move(item), "keyframe");
  }
  if (auto* graph = std::get_if<common::PoseGraph>(&message)) {
    Item item{Item::Kind::kPoseGraph, node, nullptr, nullptr};
    item.pose_graph = std::make_shared<const common::PoseGraph>(std::move(*graph));
    item.sequence = sequence;
    item.session = session;
    return Push(std::move(item), "pose graph");
  }
  DSLAM_VLOG(1, kModule) << "ignoring " << common::MessageName(message) << " from node " << node;
  return false;
}

void InputModule::NodeConnected(uint32_t node) {
  Push({Item::Kind::kConnected, node, nullptr, nullptr}, "connect event");
}

void InputModule::NodeDisconnected(uint32_t node) {
  Push({Item::Kind::kDisconnected, node, nullptr, nullptr}, "disconnect event");
}

void InputModule::Stop() {
  queue_.Close();
  if (thread_.joinable()) thread_.join();
}

void InputModule::Run() {
  while (auto item = queue_.Pop()) {
    Handle(*item);
    const bool data = item->kind == Item::Kind::kKeyframe || item->kind == Item::Kind::kPoseGraph;
    if (data && item->sequence != 0 && ack_sink_) ack_sink_(item->node, item->session, item->sequence);
  }
}

void InputModule::Handle(const Item& item) {
  switch (item.kind) {
    case Item::Kind::kKeyframe: {
      if (store_->Contains(item.keyframe->id)) {
        duplicates_++;
        DSLAM_LOG(INFO, kModule) << "duplicate keyframe " << item.keyframe->id.ToString()
                                 << " from node " << item.node << " ignored (resent)";
        break;
      }
      const size_t count = store_->Add(store_filter_ ? store_filter_(item.keyframe) : item.keyframe);
      for (KeyframeSink* sink : sinks_) sink->OnKeyframe(item.keyframe);
      // After the sinks: with --state-dir the line means "persisted", as the ack does.
      DSLAM_LOG(INFO, kModule) << "keyframe " << item.keyframe->id.ToString() << " from node "
                               << item.node << " (" << item.keyframe->features.size()
                               << " features; " << count << " keyframes from this node)";
      break;
    }
    case Item::Kind::kPoseGraph:
      if (!store_->SetPoseGraph(item.node, item.pose_graph)) {
        DSLAM_LOG(INFO, kModule) << "stale or duplicate pose graph revision " << item.pose_graph->revision
                                 << " from node " << item.node << " ignored";
        break;
      }
      DSLAM_LOG(INFO, kModule) << "pose graph revision " << item.pose_graph->revision
                               << " from node " << item.node << " ("
                               << item.pose_graph->vertices.size() << " vertices, "
                               << item.pose_graph->edges.size() << " edges)";
      for (KeyframeSink* sink : sinks_) sink->OnPoseGraph(item.pose_graph);
      break;
    case Item::Kind::kConnected:
      for (KeyframeSink* sink : sinks_) sink->OnNodeConnected(item.node);
      break;
    case Item::Kind::kDisconnected:
      for (KeyframeSink* sink : sinks_) sink->OnNodeDisconnected(item.node);
      break;
  }
}

}  // namespace dslam::mnode
