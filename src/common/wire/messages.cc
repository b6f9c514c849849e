#include "common/wire/messages.h"

namespace dslam::common {

const char* NodeRoleName(NodeRole role) {
  switch (role) {
    case NodeRole::kEnode: return "enode";
    case NodeRole::kMnode: return "mnode";
    default: return "unspecified";
  }
}

const char* RefuseReasonName(RefuseReason reason) {
  switch (reason) {
    case RefuseReason::kProtocolVersion: return "protocol version mismatch";
    case RefuseReason::kInvalidNodeId: return "invalid node id";
    case RefuseReason::kDuplicateNodeId: return "duplicate node id";
    case RefuseReason::kRole: return "unexpected role";
    case RefuseReason::kShuttingDown: return "shutting down";
    case RefuseReason::kAuthFailed: return "authentication failed";
    default: return "unspecified";
  }
}

bool IsPermanent(RefuseReason reason) {
  return reason == RefuseReason::kProtocolVersion || reason == RefuseReason::kInvalidNodeId ||
         reason == RefuseReason::kRole || reason == RefuseReason::kAuthFailed;
}

const char* MessageName(const Message& message) {
  static const char* const kNames[] = {"hello",     "hello_ack",  "hello_refuse", "heartbeat",
                                       "ack",       "fragment",   "loop_closure", "merge",
                                       "keyframe",  "pose_graph", "map_transfer",
                                       "virtual_object", "auth_challenge", "auth_response"};
  static_assert(sizeof(kNames) / sizeof(kNames[0]) == std::variant_size_v<Message>);
  return kNames[message.index()];
}

bool IsControlProtocol(const Message& message) {
  return std::holds_alternative<Hello>(message) || std::holds_alternative<HelloAck>(message) ||
         std::holds_alternative<HelloRefuse>(message) ||
         std::holds_alternative<Heartbeat>(message) || std::holds_alternative<Ack>(message) ||
         std::holds_alternative<Fragment>(message) ||
         std::holds_alternative<AuthChallenge>(message) ||
         std::holds_alternative<AuthResponse>(message);
}

}  // namespace dslam::common
