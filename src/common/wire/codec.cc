#include "common/wire/codec.h"

#include <limits>

#include "common/wire/proto_convert.h"

namespace dslam::common {
namespace {

// Fills the envelope's payload from the message; fails only on unrepresentable input.
struct PayloadToProto {
  proto::Envelope* out;
  const CodecOptions& options;

  Status operator()(const Hello& m) { return ToProto(m, out->mutable_hello()), Status::Ok(); }
  Status operator()(const HelloAck& m) {
    return ToProto(m, out->mutable_hello_ack()), Status::Ok();
  }
  Status operator()(const HelloRefuse& m) {
    return ToProto(m, out->mutable_hello_refuse()), Status::Ok();
  }
  Status operator()(const Heartbeat& m) {
    return ToProto(m, out->mutable_heartbeat()), Status::Ok();
  }
  Status operator()(const Ack& m) { return ToProto(m, out->mutable_ack()), Status::Ok(); }
  Status operator()(const Fragment& m) {
    return ToProto(m, out->mutable_fragment()), Status::Ok();
  }
  Status operator()(const LoopClosureCommand& m) {
    return ToProto(m, out->mutable_loop_closure()), Status::Ok();
  }
  Status operator()(const MergeCommand& m) {
    return ToProto(m, out->mutable_merge()), Status::Ok();
  }
  Status operator()(const Keyframe& m) {
    return ToProto(m, options.depth, out->mutable_keyframe());
  }
  Status operator()(const PoseGraph& m) {
    return ToProto(m, out->mutable_pose_graph()), Status::Ok();
  }
  Status operator()(const MapTransfer& m) {
    return ToProto(m, options.depth, out->mutable_map_transfer());
  }
  Status operator()(const AuthChallenge& m) {
    return ToProto(m, out->mutable_auth_challenge()), Status::Ok();
  }
  Status operator()(const AuthResponse& m) {
    return ToProto(m, out->mutable_auth_response()), Status::Ok();
  }
  Status operator()(const VirtualObject& m) {
    return ToProto(m, out->mutable_virtual_object()), Status::Ok();
  }
};

template <typename Internal, typename Proto>
Result<Message> Convert(const Proto& in) {
  Internal value;
  Status status = FromProto(in, &value);
  if (!status.ok()) return status;
  return Message(std::move(value));
}

Result<Message> PayloadFromProto(const proto::Envelope& in) {
  using E = proto::Envelope;
  switch (in.payload_case()) {
    case E::kHello: return Convert<Hello>(in.hello());
    case E::kHelloAck: return Convert<HelloAck>(in.hello_ack());
    case E::kHelloRefuse: return Convert<HelloRefuse>(in.hello_refuse());
    case E::kHeartbeat: return Convert<Heartbeat>(in.heartbeat());
    case E::kAck: return Convert<Ack>(in.ack());
    case E::kFragment: return Convert<Fragment>(in.fragment());
    case E::kAuthChallenge: return Convert<AuthChallenge>(in.auth_challenge());
    case E::kAuthResponse: return Convert<AuthResponse>(in.auth_response());
    case E::kLoopClosure: return Convert<LoopClosureCommand>(in.loop_closure());
    case E::kMerge: return Convert<MergeCommand>(in.merge());
    case E::kKeyframe: return Convert<Keyframe>(in.keyframe());
    case E::kPoseGraph: return Convert<PoseGraph>(in.pose_graph());
    case E::kMapTransfer: return Convert<MapTransfer>(in.map_transfer());
    case E::kVirtualObject: return Convert<VirtualObject>(in.virtual_object());
    case E::PAYLOAD_NOT_SET: break;
  }
  return Status::Error("envelope has no (known) payload");
}

}  // namespace

Result<std::string> Encode(const Envelope& envelope, const CodecOptions& options) {
  proto::Envelope out;
  out.set_protocol_version(envelope.protocol_version);
  out.set_sequence(envelope.sequence);
  out.set_sender(envelope.sender);
  Status status = std::visit(PayloadToProto{&out, options}, envelope.payload);
  if (!status.ok()) return status.WithContext(std::string("encoding ") +
                                              MessageName(envelope.payload));
  std::string bytes;
  if (!out.SerializeToString(&bytes)) return Status::Error("protobuf serialization failed");
  return bytes;
}

Result<Envelope> Decode(std::string_view bytes) {
  if (bytes.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    return Status::Error("envelope too large to parse");
  proto::Envelope in;
  if (!in.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Status::Error("malformed protobuf envelope (" + std::to_string(bytes.size()) +
                         " bytes)");
  if (in.protocol_version() == 0) return Status::Error("envelope without protocol version");
  auto payload = PayloadFromProto(in);
  if (!payload.ok()) return payload.status().WithContext("decoding envelope");
  Envelope out;
  out.protocol_version = in.protocol_version();
  out.sequence = in.sequence();
  out.sender = in.sender();
  out.payload = std::move(payload).value();
  return out;
}

Keyframe WithConfidentDepthOnly(const Keyframe& kf, double t) {
  Keyframe out = kf;
  if (t <= 0 || kf.inv_depth.empty()) return out;
  out.inv_depth = kf.inv_depth.clone();
  out.variance = kf.variance.clone();
  for (int y = 0; y < out.inv_depth.rows; ++y) {
    float* d = out.inv_depth.ptr<float>(y);
    float* v = out.variance.ptr<float>(y);
    for (int x = 0; x < out.inv_depth.cols; ++x)
      if (!(d[x] > 0) || !(v[x] < t * d[x])) d[x] = v[x] = 0.f;
  }
  return out;
}

Result<KeyframeWireSize> MeasureKeyframe(uint32_t sender, const Keyframe& keyframe,
                                         const CodecOptions& options) {
  proto::Envelope out;
  out.set_protocol_version(kProtocolVersion);
  out.set_sender(sender);
  DSLAM_RETURN_IF_ERROR(ToProto(keyframe, options.depth, out.mutable_keyframe()));
  const proto::Keyframe& k = out.keyframe();
  KeyframeWireSize size;
  size.total = out.ByteSizeLong();
  size.image = k.image_png().size() + k.image_jpeg().size();
  size.depth_mask = k.depth().mask().size();
  size.depth_inv_depth = k.depth().inv_depth().size();
  size.depth_variance = k.depth().variance().size();
  for (const proto::KeyframeFeature& f : k.features()) {
    size.features += f.ByteSizeLong();
    size.descriptors += f.descriptor_bytes().size();
  }
  size.features += k.packed_features().ByteSizeLong();
  size.descriptors += k.packed_features().descriptors().size();
  return size;
}

}  // namespace dslam::common
