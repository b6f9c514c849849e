#include "common/wire/keyframe_file.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/wire/codec.h"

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
  uint64_t size = bytes->size();
  for (int i = 0; i < 8; ++i) header.push_back(static_cast<char>((size >> (8 * i)) & 0xff));
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::Error("cannot write " + tmp);
    out << header << *bytes;
    out.flush();
    if (!out) return Status::Error("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Status::Error("cannot rename " + tmp + ": " + ec.message());
  return Status::Ok();
}

Result<Keyframe> ReadKeyframeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.size() < kHeaderBytes ||
      std::memcmp(data.data(), kKeyframeFileMagic, sizeof(kKeyframeFileMagic)) != 0) {
    if (data.size() < sizeof(kKeyframeFileMagic) &&
        data.compare(0, data.size(), kKeyframeFileMagic, data.size()) == 0)
      return Status::Error(path + ": truncated keyframe file (" + std::to_string(data.size()) +
                           " bytes, shorter than its header)");
    return Status::Error(path + ": not a dslam keyframe file (no DSLMKF01 header)");
  }
  uint64_t size = 0;
  for (int i = 0; i < 8; ++i)
    size |= static_cast<uint64_t>(static_cast<unsigned char>(data[sizeof(kKeyframeFileMagic) + i]))
            << (8 * i);
  if (size > kMaxPayloadBytes)
    return Status::Error(path + ": keyframe payload of " + std::to_string(size) + " bytes refused");
  const uint64_t have = data.size() - kHeaderBytes;
  if (have < size)
    return Status::Error(path + ": truncated keyframe file (" + std::to_string(have) + " of " +
                         std::to_string(size) + " payload bytes)");
  if (have > size)
    return Status::Error(path + ": " + std::to_string(have - size) +
                         " unexpected bytes after the keyframe");
  auto envelope = Decode(std::string_view(data).substr(kHeaderBytes));
  if (!envelope.ok()) return envelope.status().WithContext(path);
  auto* kf = std::get_if<Keyframe>(&envelope->payload);
  if (!kf)
    return Status::Error(path + ": holds a " + std::string(MessageName(envelope->payload)) +
                         " message, not a keyframe");
  return std::move(*kf);
}

}  // namespace dslam::common
