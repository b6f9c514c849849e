#include "common/wire/keyframe_file.h"

#include <cstdio>

#include "common/core/file_format.h"
#include "common/wire/codec.h"
#include "common/wire/proto_convert.h"

namespace dslam::common {
namespace {
constexpr size_t kHeaderBytes = sizeof(kKeyframeFileMagic) + 8;
// Far above any keyframe (a 4096x4096 image with depth is ~100 MB uncompressed).
constexpr uint64_t kMaxPayloadBytes = 512ull << 20;
}  // namespace

std::string KeyframeFileName(KeyframeId id) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%u_%06u%s", id.node, id.local, kKeyframeFileExtension);
  return buf;
}

Status WriteKeyframeFile(const Keyframe& keyframe, const std::string& path) {
  CodecOptions options;
  options.depth.jpeg_quality = 0;  // PNG
  options.depth.inv_depth_bits = 16;
  options.depth.variance_bits = 16;
  options.depth.image_downscale = 1;  // full resolution, every feature, exact descriptors
  options.depth.depth_downscale = 1;
  options.depth.max_features = 0;
  options.depth.descriptor_bits = 8;
  options.depth.round_feature_geometry = false;
  Envelope envelope;
  envelope.sender = MapOwner(keyframe.id.node);
  envelope.payload = keyframe;
  auto bytes = Encode(envelope, options);
  if (!bytes.ok()) return bytes.status().WithContext("encoding keyframe " + keyframe.id.ToString());
  std::string header(kKeyframeFileMagic, sizeof(kKeyframeFileMagic));
  AppendLe(bytes->size(), 8, &header);
  return WriteFileAtomically(path, header + *bytes);
}

Result<Keyframe> ReadKeyframeFile(const std::string& path) {
  auto read = ReadWholeFile(path);
  if (!read.ok()) return read.status();
  const std::string& data = *read;
  const std::string_view magic(kKeyframeFileMagic, sizeof(kKeyframeFileMagic));
  const MagicMatch match = MatchMagic(data, magic);
  if (match == MagicMatch::kTruncated || (match == MagicMatch::kYes && data.size() < kHeaderBytes))
    return Status::Error(path + ": truncated keyframe file (" + std::to_string(data.size()) +
                         " bytes, shorter than its header)");
  if (match == MagicMatch::kNo)
    return Status::Error(path + ": not a dslam keyframe file (no DSLMKF01 header)");
  const uint64_t size = ReadLe(data.data() + magic.size(), 8);
  if (size > kMaxPayloadBytes)
    return Status::Error(path + ": keyframe payload of " + std::to_string(size) + " bytes refused");
  const uint64_t have = data.size() - kHeaderBytes;
  if (have < size)
    return Status::Error(path + ": truncated keyframe file (" + std::to_string(have) + " of " +
                         std::to_string(size) + " payload bytes)");
  if (have > size)
    return Status::Error(path + ": " + std::to_string(have - size) +
                         " unexpected bytes after the keyframe");
  const std::string_view payload = std::string_view(data).substr(kHeaderBytes);
  proto::Envelope in;
  if (in.ParseFromArray(payload.data(), static_cast<int>(payload.size())) &&
      in.protocol_version() != 0 && in.payload_case() == proto::Envelope::kKeyframe) {
    // A standalone enode (no --node-id) is node 0. The wire refuses that id (0 = unset, for
    // network messages); a node's own diagnostic file holds it: decoded (and so validated)
    // under the last node id, then given its id back.
    const KeyframeId id = KeyframeId::FromPacked(in.keyframe().id());
    if (MapOwner(id.node) == 0)
      in.mutable_keyframe()->set_id(KeyframeId{id.node | kMaxNodeId, id.local}.Packed());
    Keyframe kf;
    const Status decoded = FromProto(in.keyframe(), &kf);
    if (!decoded.ok()) return decoded.WithContext(path + ": keyframe " + id.ToString());
    kf.id = id;
    return kf;
  }
  auto envelope = Decode(payload);  // says what is wrong, or what the file holds instead
  if (!envelope.ok()) return envelope.status().WithContext(path);
  return Status::Error(path + ": holds a " + std::string(MessageName(envelope->payload)) +
                       " message, not a keyframe");
}

}  // namespace dslam::common
