#include "common/net/mnode_link.h"

#include <algorithm>

#include "common/core/logging.h"
#include "common/net/auth.h"

namespace dslam::common {
namespace {
constexpr const char* kModule = "mnode-link";
constexpr uint64_t kPoseGraphCoalesceKey = 1;
}  // namespace

Status MnodeLink::Start(const std::string& host, uint16_t port, uint32_t node_id,
                        const std::string& listen_address, Handlers handlers,
                        const MnodeLinkOptions& options) {
  handlers_ = std::move(handlers);
  ClientOptions client;
  client.host = host;
  client.port = port;
  client.node_id = node_id;
  client.role = NodeRole::kEnode;
  client.listen_address = listen_address;
  client.initial_backoff = options.initial_backoff;
  client.max_backoff = options.max_backoff;
  client.connection = options.connection;
  client.connection.queue.max_bulk_messages = options.max_queued_keyframes;
  client.reliable = options.reliable;
  client.outbox = options.outbox;
  client.outbox.max_messages = std::min(options.outbox.max_messages, options.max_queued_keyframes);
  if (!options.key_file.empty()) {
    auto key = LoadKeyFile(options.key_file);
    if (!key.ok()) return key.status();
    client.connection.auth_key = std::move(key).value();
  }
  ClientCallbacks callbacks;
  callbacks.on_message = [this](Envelope envelope) {
    if (auto* loop = std::get_if<LoopClosureCommand>(&envelope.payload)) {
      DSLAM_LOG(INFO, kModule) << "loop closure command " << loop->a.ToString() << " <-> "
                               << loop->b.ToString();
      if (handlers_.on_loop_closure) handlers_.on_loop_closure(std::move(*loop));
    } else if (auto* merge = std::get_if<MergeCommand>(&envelope.payload)) {
      DSLAM_LOG(INFO, kModule) << "merge command with node " << merge->peer_node << " at "
                               << merge->peer_address;
      if (handlers_.on_merge) handlers_.on_merge(std::move(*merge));
    } else {
      DSLAM_VLOG(1, kModule) << "ignoring " << MessageName(envelope.payload) << " from mnode";
    }
  };
  callbacks.on_connected = [this](const HelloAck&) {
    if (handlers_.on_link_state) handlers_.on_link_state(true);
  };
  callbacks.on_disconnected = [this](const Status&) {
    if (handlers_.on_link_state) handlers_.on_link_state(false);
  };
  return client_.Start(client, std::move(callbacks));
}

bool MnodeLink::Queue(const Message& message, Priority priority, uint64_t coalesce_key,
                      const std::string& what, size_t* queued_bytes) {
  const Status status = client_.Send(message, priority, coalesce_key, queued_bytes);
  if (!status.ok()) {
    DSLAM_LOG(WARNING, kModule) << "dropped " << what << ": " << status.message() << " ("
                                << client_.stats().bulk_dropped.load() << " dropped so far)";
    return false;
  }
  return true;
}

bool MnodeLink::SendKeyframe(const Keyframe& keyframe, size_t* queued_bytes) {
  return Queue(keyframe, Priority::kBulk, 0, "keyframe " + keyframe.id.ToString(), queued_bytes);
}

bool MnodeLink::SendPoseGraph(const PoseGraph& pose_graph, size_t* queued_bytes) {
  return Queue(pose_graph, Priority::kBulk, kPoseGraphCoalesceKey,
               "pose graph revision " + std::to_string(pose_graph.revision), queued_bytes);
}

bool MnodeLink::SendVirtualObject(const VirtualObject& object, size_t* queued_bytes) {
  return Queue(object, Priority::kControl, 0, "virtual object " + std::to_string(object.id),
               queued_bytes);
}

}  // namespace dslam::common
