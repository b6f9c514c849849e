// ToProto/FromProto of the basic types and of the control messages.
#include <cmath>

#include "common/wire/proto_convert.h"

namespace dslam::common {
namespace {

bool Finite(double v) { return std::isfinite(v); }

Status CheckAddress(const std::string& address, const char* what) {
  if (address.size() > kMaxAddressLength)
    return Status::Error(std::string(what) + " longer than " + std::to_string(kMaxAddressLength));
  return Status::Ok();
}

Status RoleFromProto(proto::NodeRole in, NodeRole* out) {
  switch (in) {
    case proto::NODE_ROLE_UNSPECIFIED: *out = NodeRole::kUnspecified; return Status::Ok();
    case proto::NODE_ROLE_ENODE: *out = NodeRole::kEnode; return Status::Ok();
    case proto::NODE_ROLE_MNODE: *out = NodeRole::kMnode; return Status::Ok();
    default: return Status::Error("unknown node role " + std::to_string(in));
  }
}

}  // namespace

void ToProto(const Sim3d& in, proto::Sim3* out) {
  out->set_tx(in.translation.x());
  out->set_ty(in.translation.y());
  out->set_tz(in.translation.z());
  out->set_qx(in.rotation.x());
  out->set_qy(in.rotation.y());
  out->set_qz(in.rotation.z());
  out->set_qw(in.rotation.w());
  out->set_scale(in.scale);
}

Status FromProto(const proto::Sim3& in, Sim3d* out) {
  const double values[] = {in.tx(), in.ty(), in.tz(), in.qx(), in.qy(), in.qz(), in.qw(),
                           in.scale()};
  for (double v : values)
    if (!Finite(v)) return Status::Error("Sim3 has a non-finite value");
  if (!(in.scale() > 0.0)) return Status::Error("Sim3 scale must be > 0");
  const Eigen::Quaterniond q(in.qw(), in.qx(), in.qy(), in.qz());
  if (std::abs(q.norm() - 1.0) > 1e-6)
    return Status::Error("Sim3 quaternion is not unit norm (norm " + std::to_string(q.norm()) + ")");
  *out = Sim3d(q, Eigen::Vector3d(in.tx(), in.ty(), in.tz()), in.scale());
  return Status::Ok();
}

void ToProto(const PinholeCamera& in, proto::CameraIntrinsics* out) {
  out->set_width(static_cast<uint32_t>(std::max(in.width, 0)));
  out->set_height(static_cast<uint32_t>(std::max(in.height, 0)));
  out->set_fx(in.fx);
  out->set_fy(in.fy);
  out->set_cx(in.cx);
  out->set_cy(in.cy);
  if (in.HasDistortion())
    for (double d : in.distortion) out->add_distortion(d);
}

Status FromProto(const proto::CameraIntrinsics& in, PinholeCamera* out) {
  if (in.width() == 0 || in.height() == 0 || in.width() > kMaxImageSide ||
      in.height() > kMaxImageSide) {
    return Status::Error("camera size " + std::to_string(in.width()) + "x" +
                         std::to_string(in.height()) + " outside 1.." +
                         std::to_string(kMaxImageSide));
  }
  if (!Finite(in.fx()) || !Finite(in.fy()) || !Finite(in.cx()) || !Finite(in.cy()) ||
      !(in.fx() > 0) || !(in.fy() > 0)) {
    return Status::Error("camera intrinsics must be finite with positive focal lengths");
  }
  if (in.distortion_size() != 0 && in.distortion_size() != 5)
    return Status::Error("camera distortion must have 0 or 5 coefficients");
  PinholeCamera camera;
  camera.width = static_cast<int>(in.width());
  camera.height = static_cast<int>(in.height());
  camera.fx = in.fx();
  camera.fy = in.fy();
  camera.cx = in.cx();
  camera.cy = in.cy();
  for (int i = 0; i < in.distortion_size(); ++i) {
    if (!Finite(in.distortion(i))) return Status::Error("camera distortion is not finite");
    camera.distortion[i] = in.distortion(i);
  }
  *out = camera;
  return Status::Ok();
}

Status CheckNodeId(uint32_t node, const char* what) {
  if (IsValidNodeId(node)) return Status::Ok();
  return Status::Error(std::string(what) + ": invalid node id " + std::to_string(node) +
                       " (valid: 1.." + std::to_string(kMaxNodeId) + ")");
}

Status KeyframeIdFromProto(uint64_t packed, KeyframeId* out) {
  *out = KeyframeId::FromPacked(packed);
  if (IsValidMapId(out->node)) return Status::Ok();
  return Status::Error("keyframe id: invalid node id " + std::to_string(MapOwner(out->node)) + " in map id " +
                       std::to_string(out->node) + " (valid nodes: 1.." + std::to_string(kMaxNodeId) + ")");
}

void ToProto(const Hello& in, proto::Hello* out) {
  out->set_node_id(in.node_id);
  out->set_role(static_cast<proto::NodeRole>(in.role));
  out->set_protocol_version(in.protocol_version);
  out->set_listen_address(in.listen_address);
  out->set_software(in.software);
  out->set_auth_nonce(in.auth_nonce);
}

// Node id and version are checked by the handshake so that the refusal can say why.
Status FromProto(const proto::Hello& in, Hello* out) {
  DSLAM_RETURN_IF_ERROR(RoleFromProto(in.role(), &out->role));
  DSLAM_RETURN_IF_ERROR(CheckAddress(in.listen_address(), "hello listen_address"));
  if (in.software().size() > kMaxAddressLength) return Status::Error("hello software too long");
  if (!in.auth_nonce().empty() && in.auth_nonce().size() != kAuthNonceBytes)
    return Status::Error("hello auth_nonce must be empty or " + std::to_string(kAuthNonceBytes) +
                         " bytes");
  out->auth_nonce = in.auth_nonce();
  out->node_id = in.node_id();
  out->protocol_version = in.protocol_version();
  out->listen_address = in.listen_address();
  out->software = in.software();
  return Status::Ok();
}

void ToProto(const HelloAck& in, proto::HelloAck* out) {
  out->set_node_id(in.node_id);
  out->set_role(static_cast<proto::NodeRole>(in.role));
  out->set_protocol_version(in.protocol_version);
  out->set_heartbeat_interval_ms(in.heartbeat_interval_ms);
  out->set_auth_proof(in.auth_proof);
  out->set_acknowledges(in.acknowledges);
}

Status FromProto(const proto::HelloAck& in, HelloAck* out) {
  DSLAM_RETURN_IF_ERROR(RoleFromProto(in.role(), &out->role));
  DSLAM_RETURN_IF_ERROR(CheckNodeId(in.node_id(), "hello_ack"));
  out->node_id = in.node_id();
  out->protocol_version = in.protocol_version();
  out->heartbeat_interval_ms = in.heartbeat_interval_ms();
  if (!in.auth_proof().empty() && in.auth_proof().size() != kAuthMacBytes)
    return Status::Error("hello_ack auth_proof must be empty or " +
                         std::to_string(kAuthMacBytes) + " bytes");
  out->auth_proof = in.auth_proof();
  out->acknowledges = in.acknowledges();
  return Status::Ok();
}

void ToProto(const HelloRefuse& in, proto::HelloRefuse* out) {
  out->set_reason(static_cast<proto::HelloRefuse::Reason>(in.reason));
  out->set_detail(in.detail);
  out->set_protocol_version(in.protocol_version);
}

Status FromProto(const proto::HelloRefuse& in, HelloRefuse* out) {
  if (!proto::HelloRefuse::Reason_IsValid(in.reason()))
    return Status::Error("unknown refuse reason " + std::to_string(in.reason()));
  if (in.detail().size() > 4096) return Status::Error("refuse detail too long");
  out->reason = static_cast<RefuseReason>(in.reason());
  out->detail = in.detail();
  out->protocol_version = in.protocol_version();
  return Status::Ok();
}

void ToProto(const Heartbeat& in, proto::Heartbeat* out) { out->set_sent_unix_ns(in.sent_unix_ns); }
Status FromProto(const proto::Heartbeat& in, Heartbeat* out) {
  out->sent_unix_ns = in.sent_unix_ns();
  return Status::Ok();
}

void ToProto(const Ack& in, proto::Ack* out) { out->set_sequence(in.sequence); }
Status FromProto(const proto::Ack& in, Ack* out) {
  out->sequence = in.sequence();
  return Status::Ok();
}

void ToProto(const Fragment& in, proto::Fragment* out) {
  out->set_message_id(in.message_id);
  out->set_total_bytes(in.total_bytes);
  out->set_offset(in.offset);
  out->set_data(in.data);
}

Status FromProto(const proto::Fragment& in, Fragment* out) {
  if (in.data().empty()) return Status::Error("empty fragment");
  if (in.offset() > in.total_bytes() || in.data().size() > in.total_bytes() - in.offset())
    return Status::Error("fragment extends past its message");
  out->message_id = in.message_id();
  out->total_bytes = in.total_bytes();
  out->offset = in.offset();
  out->data = in.data();
  return Status::Ok();
}

void ToProto(const AuthChallenge& in, proto::AuthChallenge* out) { out->set_nonce(in.nonce); }
Status FromProto(const proto::AuthChallenge& in, AuthChallenge* out) {
  if (in.nonce().size() != kAuthNonceBytes)
    return Status::Error("auth_challenge nonce must be " + std::to_string(kAuthNonceBytes) +
                         " bytes");
  out->nonce = in.nonce();
  return Status::Ok();
}

void ToProto(const AuthResponse& in, proto::AuthResponse* out) { out->set_mac(in.mac); }
Status FromProto(const proto::AuthResponse& in, AuthResponse* out) {
  if (in.mac().size() != kAuthMacBytes)
    return Status::Error("auth_response mac must be " + std::to_string(kAuthMacBytes) + " bytes");
  out->mac = in.mac();
  return Status::Ok();
}

}  // namespace dslam::common
