#include "common/wire/map_file.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/wire/codec.h"
#include "common/wire/keyframe_file.h"

namespace dslam::common {
namespace {

constexpr size_t kHeaderBytes = sizeof(kMapFileMagic) + 4 + 4;
constexpr size_t kRecordHeaderBytes = 8 + 4;
// Far above any keyframe (a 4096x4096 image with exact depth is ~200 MB uncompressed).
constexpr uint64_t kMaxRecordBytes = 512ull << 20;
constexpr uint32_t kMaxRecords = 1u << 20;

void PutLe(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint64_t GetLe(const char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

uint32_t Crc32(const std::string& bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths: feed large payloads in pieces.
  size_t done = 0;
  while (done < bytes.size()) {
    const size_t n = std::min<size_t>(bytes.size() - done, 1u << 30);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), static_cast<uInt>(n));
    done += n;
  }
  return static_cast<uint32_t>(crc);
}

// Reads exactly n bytes; false at end of file.
bool ReadExactly(std::ifstream& in, size_t n, std::string* out) {
  out->resize(n);
  in.read(out->data(), static_cast<std::streamsize>(n));
  const size_t got = static_cast<size_t>(in.gcount());
  out->resize(got);
  return got == n;
}

}  // namespace

Status WriteMapFile(const SavedMap& map, const std::string& path) {
  const uint32_t node = map.pose_graph.node;
  if (map.keyframes.size() + 1 > kMaxRecords)
    return Status::Error("map of " + std::to_string(map.keyframes.size()) + " keyframes is too large");
  CodecOptions options;
  options.depth = DepthCodecOptions::Lossless();
  const std::string tmp = path + ".tmp";
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) return Status::Error("cannot write " + tmp);
  std::string header(kMapFileMagic, sizeof(kMapFileMagic));
  PutLe(kMapFileVersion, 4, &header);
  PutLe(map.keyframes.size() + 1, 4, &header);
  out << header;
  auto write_record = [&](Message payload, const std::string& what) -> Status {
    Envelope envelope;
    envelope.sender = node;
    envelope.payload = std::move(payload);
    Result<std::string> bytes = Encode(envelope, options);
    if (!bytes.ok()) return bytes.status().WithContext("encoding " + what);
    if (bytes->size() > kMaxRecordBytes)
      return Status::Error(what + ": " + std::to_string(bytes->size()) + " bytes, too large");
    std::string record_header;
    PutLe(bytes->size(), 8, &record_header);
    PutLe(Crc32(*bytes), 4, &record_header);
    out << record_header << *bytes;
    return out ? Status::Ok() : Status::Error("cannot write " + tmp);
  };
  DSLAM_RETURN_IF_ERROR(write_record(map.pose_graph, "the pose graph"));
  for (const Keyframe& kf : map.keyframes)
    DSLAM_RETURN_IF_ERROR(write_record(kf, "keyframe " + kf.id.ToString()));
  out.flush();
  if (!out) return Status::Error("cannot write " + tmp);
  out.close();
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Status::Error("cannot rename " + tmp + ": " + ec.message());
  return Status::Ok();
}

Result<SavedMap> ReadMapFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open");
  std::string header;
  const bool full_header = ReadExactly(in, kHeaderBytes, &header);
  const size_t magic_have = std::min(header.size(), sizeof(kMapFileMagic));
  if (header.compare(0, magic_have, kMapFileMagic, magic_have) != 0 || header.empty()) {
    if (header.size() >= sizeof(kKeyframeFileMagic) &&
        std::memcmp(header.data(), kKeyframeFileMagic, sizeof(kKeyframeFileMagic)) == 0)
      return Status::Error(path + ": a single-keyframe file (.dkf), not a map file");
    return Status::Error(path + ": not a dslam map file (no DSLAMMAP header)");
  }
  if (!full_header)
    return Status::Error(path + ": truncated map file (" + std::to_string(header.size()) +
                         " bytes, shorter than its header)");
  const uint32_t version = static_cast<uint32_t>(GetLe(header.data() + 8, 4));
  if (version > kMapFileVersion)
    return Status::Error(path + ": map file format version " + std::to_string(version) +
                         " is newer than this build reads (" + std::to_string(kMapFileVersion) +
                         "); use a newer enode");
  if (version == 0) return Status::Error(path + ": invalid map file format version 0");
  const uint32_t records = static_cast<uint32_t>(GetLe(header.data() + 12, 4));
  if (records == 0 || records > kMaxRecords)
    return Status::Error(path + ": implausible record count " + std::to_string(records));

  SavedMap map;
  bool have_graph = false;
  std::set<KeyframeId> ids;
  std::string bytes;
  for (uint32_t i = 0; i < records; ++i) {
    const std::string where = path + ": record " + std::to_string(i + 1) + " of " +
                              std::to_string(records);
    if (!ReadExactly(in, kRecordHeaderBytes, &bytes))
      return Status::Error(where + ": truncated map file (the file ends " +
                           (bytes.empty() ? "before it" : "inside its header") + ")");
    const uint64_t size = GetLe(bytes.data(), 8);
    const uint32_t crc = static_cast<uint32_t>(GetLe(bytes.data() + 8, 4));
    if (size == 0 || size > kMaxRecordBytes)
      return Status::Error(where + ": implausible length " + std::to_string(size) + " (corrupt file)");
    if (!ReadExactly(in, size, &bytes))
      return Status::Error(where + ": truncated map file (" + std::to_string(bytes.size()) + " of " +
                           std::to_string(size) + " bytes)");
    if (Crc32(bytes) != crc) return Status::Error(where + ": CRC mismatch (corrupt file)");
    Result<Envelope> envelope = Decode(bytes);
    if (!envelope.ok()) return envelope.status().WithContext(where);
    if (auto* graph = std::get_if<PoseGraph>(&envelope->payload)) {
      if (have_graph) return Status::Error(where + ": a second pose graph");
      have_graph = true;
      map.pose_graph = std::move(*graph);
    } else if (auto* kf = std::get_if<Keyframe>(&envelope->payload)) {
      if (!ids.insert(kf->id).second)
        return Status::Error(where + ": keyframe " + kf->id.ToString() + " appears twice");
      map.keyframes.push_back(std::move(*kf));
    } else {
      return Status::Error(where + ": unexpected " + std::string(MessageName(envelope->payload)) +
                           " message");
    }
  }
  if (in.peek() != std::char_traits<char>::eof())
    return Status::Error(path + ": unexpected bytes after the last record");
  if (!have_graph) return Status::Error(path + ": no pose graph");
  for (const Keyframe& kf : map.keyframes)
    if (MapOwner(kf.id.node) != map.pose_graph.node)
      return Status::Error(path + ": keyframe " + kf.id.ToString() + " is not of node " +
                           std::to_string(map.pose_graph.node));
  return map;
}

}  // namespace dslam::common
