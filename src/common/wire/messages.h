// Messages as the network code and the daemons see them: the map data model of
// common/map/map_types.h plus the control messages of the wire protocol. No protobuf here;
// common/wire/codec.h turns an Envelope into bytes and back (docs/protocol.md).
#pragma once

#include <cstdint>
#include <string>
#include <variant>

#include "common/map/map_types.h"

namespace dslam::common {

// Bumped only for incompatible wire changes; peers with another version are refused.
inline constexpr uint32_t kProtocolVersion = 2;
// Valid node ids are 1..kMaxNodeId; 0 means "unset".
inline constexpr uint32_t kMaxNodeId = 65535;
inline bool IsValidNodeId(uint32_t id) { return id >= 1 && id <= kMaxNodeId; }
static_assert(kMaxNodeId == MapOwner(0xffffffffu), "node ids fill the owner bits of map ids");
// A keyframe's map id: a valid node's first map or one of its sub-maps.
inline bool IsValidMapId(uint32_t map) { return IsValidNodeId(MapOwner(map)); }

enum class NodeRole : uint8_t { kUnspecified = 0, kEnode = 1, kMnode = 2 };
const char* NodeRoleName(NodeRole role);

// First message of a connection, from the connecting side.
struct Hello {
  uint32_t node_id = 0;
  NodeRole role = NodeRole::kUnspecified;
  uint32_t protocol_version = kProtocolVersion;
  std::string listen_address;  // host:port of the peer-to-peer merge listener, "" = none
  std::string software;
  std::string auth_nonce;  // kAuthNonceBytes random bytes with a shared key, else empty
};

struct HelloAck {
  uint32_t node_id = 0;
  NodeRole role = NodeRole::kUnspecified;
  uint32_t protocol_version = kProtocolVersion;
  uint32_t heartbeat_interval_ms = 0;
  std::string auth_proof;  // HMAC from the accepting side with a shared key, else empty
  bool acknowledges = false;  // the accepting side sends Acks for data messages
};

enum class RefuseReason : uint8_t {
  kUnspecified = 0,
  kProtocolVersion = 1,  // permanent
  kInvalidNodeId = 2,    // permanent
  kDuplicateNodeId = 3,  // transient
  kRole = 4,             // permanent
  kShuttingDown = 5,     // transient
  kAuthFailed = 6,       // permanent: wrong/missing key, replayed or spoofed handshake
};
const char* RefuseReasonName(RefuseReason reason);
bool IsPermanent(RefuseReason reason);

struct HelloRefuse {
  RefuseReason reason = RefuseReason::kUnspecified;
  std::string detail;
  uint32_t protocol_version = kProtocolVersion;
};

struct Heartbeat {
  uint64_t sent_unix_ns = 0;
};

inline constexpr size_t kAuthNonceBytes = 32;
inline constexpr size_t kAuthMacBytes = 32;  // HMAC-SHA256

// Shared-key handshake (docs/protocol.md, "Authentication"): the accepting side's nonce...
struct AuthChallenge {
  std::string nonce;
};
// ... answered with an HMAC over both nonces and the claimed node id.
struct AuthResponse {
  std::string mac;
};

// Acknowledges every sequence number <= `sequence`.
struct Ack {
  uint64_t sequence = 0;
};

// One part of a bulk message split for the wire (handled inside common/net).
struct Fragment {
  uint64_t message_id = 0;
  uint64_t total_bytes = 0;
  uint64_t offset = 0;
  std::string data;
};

using Message = std::variant<Hello, HelloAck, HelloRefuse, Heartbeat, Ack, Fragment,
                             LoopClosureCommand, MergeCommand, Keyframe, PoseGraph,
                             MapTransfer, VirtualObject, AuthChallenge, AuthResponse>;

// Short name of the alternative held, for log lines ("keyframe", "merge", ...).
const char* MessageName(const Message& message);
// True for messages of the protocol itself (hello, heartbeat, ack, fragment, auth).
bool IsControlProtocol(const Message& message);

struct Envelope {
  uint32_t protocol_version = kProtocolVersion;
  uint64_t sequence = 0;
  uint32_t sender = 0;
  Message payload;
};

}  // namespace dslam::common
