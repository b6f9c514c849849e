// ToProto/FromProto for every wire message. Internal to common/wire: the only header that
// exposes generated protobuf types (everything else uses codec.h). FromProto validates and
// returns an error that names the offending field; ToProto fails only on inputs that
// cannot be represented (e.g. a non-CV_8UC1 image).
#pragma once

#include "common/core/status.h"
#include "common/wire/keyframe_codec.h"
#include "common/wire/messages.h"
#include "dslam.pb.h"

namespace dslam::common {

inline constexpr size_t kMaxFeaturesPerKeyframe = 200000;
inline constexpr size_t kMaxAddressLength = 256;

// Basic types.
void ToProto(const Sim3d& in, proto::Sim3* out);
Status FromProto(const proto::Sim3& in, Sim3d* out);
void ToProto(const PinholeCamera& in, proto::CameraIntrinsics* out);
Status FromProto(const proto::CameraIntrinsics& in, PinholeCamera* out);
Status KeyframeIdFromProto(uint64_t packed, KeyframeId* out);
Status CheckNodeId(uint32_t node, const char* what);

// Control messages.
void ToProto(const Hello& in, proto::Hello* out);
Status FromProto(const proto::Hello& in, Hello* out);
void ToProto(const HelloAck& in, proto::HelloAck* out);
Status FromProto(const proto::HelloAck& in, HelloAck* out);
void ToProto(const HelloRefuse& in, proto::HelloRefuse* out);
Status FromProto(const proto::HelloRefuse& in, HelloRefuse* out);
void ToProto(const Heartbeat& in, proto::Heartbeat* out);
Status FromProto(const proto::Heartbeat& in, Heartbeat* out);
void ToProto(const Ack& in, proto::Ack* out);
Status FromProto(const proto::Ack& in, Ack* out);
void ToProto(const Fragment& in, proto::Fragment* out);
Status FromProto(const proto::Fragment& in, Fragment* out);
void ToProto(const AuthChallenge& in, proto::AuthChallenge* out);
Status FromProto(const proto::AuthChallenge& in, AuthChallenge* out);
void ToProto(const AuthResponse& in, proto::AuthResponse* out);
Status FromProto(const proto::AuthResponse& in, AuthResponse* out);

// Map data and commands.
Status ToProto(const Keyframe& in, const DepthCodecOptions& options, proto::Keyframe* out);
Status FromProto(const proto::Keyframe& in, Keyframe* out);
void ToProto(const PoseGraph& in, proto::PoseGraph* out);
Status FromProto(const proto::PoseGraph& in, PoseGraph* out);
void ToProto(const VirtualObject& in, proto::VirtualObject* out);
Status FromProto(const proto::VirtualObject& in, VirtualObject* out);
void ToProto(const LoopClosureCommand& in, proto::LoopClosureCommand* out);
Status FromProto(const proto::LoopClosureCommand& in, LoopClosureCommand* out);
void ToProto(const MergeCommand& in, proto::MergeCommand* out);
Status FromProto(const proto::MergeCommand& in, MergeCommand* out);
Status ToProto(const MapTransfer& in, const DepthCodecOptions& options, proto::MapTransfer* out);
Status FromProto(const proto::MapTransfer& in, MapTransfer* out);

}  // namespace dslam::common
