#include "common/wire/map_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <map>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/core/file_format.h"
#include "common/wire/codec.h"
#include "common/wire/keyframe_file.h"

namespace dslam::common {
namespace {

constexpr size_t kHeaderBytes = sizeof(kMapFileMagic) + 4 + 4;
constexpr size_t kRecordHeaderBytes = kCrcRecordHeaderBytes;
// Far above any keyframe (a 4096x4096 image with exact depth is ~200 MB uncompressed).
constexpr uint64_t kMaxRecordBytes = 512ull << 20;
constexpr uint32_t kMaxRecords = 1u << 20;

// Reads exactly n bytes; false at end of file.
bool ReadExactly(std::ifstream& in, size_t n, std::string* out) {
  out->resize(n);
  in.read(out->data(), static_cast<std::streamsize>(n));
  const size_t got = static_cast<size_t>(in.gcount());
  out->resize(got);
  return got == n;
}

// One record: length, CRC, payload (an Envelope of `node` holding `payload`).
Result<std::string> EncodeRecord(Message payload, uint32_t node, const std::string& what) {
  CodecOptions options;
  options.depth = DepthCodecOptions::Lossless();
  Envelope envelope;
  envelope.sender = node;
  envelope.payload = std::move(payload);
  Result<std::string> bytes = Encode(envelope, options);
  if (!bytes.ok()) return bytes.status().WithContext("encoding " + what);
  if (bytes->size() > kMaxRecordBytes)
    return Status::Error(what + ": " + std::to_string(bytes->size()) + " bytes, too large");
  std::string record;
  AppendCrcRecord(*bytes, &record);
  return record;
}

}  // namespace

Status WriteMapFile(const SavedMap& map, const std::string& path) {
  const uint32_t node = map.pose_graph.node;
  if (map.keyframes.size() + 1 > kMaxRecords)
    return Status::Error("map of " + std::to_string(map.keyframes.size()) + " keyframes is too large");
  auto file = AtomicFile::Create(path);
  if (!file.ok()) return file.status();
  std::string header(kMapFileMagic, sizeof(kMapFileMagic));
  AppendLe(kMapFileVersion, 4, &header);
  AppendLe(map.keyframes.size() + 1, 4, &header);
  DSLAM_RETURN_IF_ERROR(file->Write(header));
  auto write_record = [&](Message payload, const std::string& what) -> Status {
    Result<std::string> record = EncodeRecord(std::move(payload), node, what);
    if (!record.ok()) return record.status();
    return file->Write(*record);
  };
  DSLAM_RETURN_IF_ERROR(write_record(map.pose_graph, "the pose graph"));
  for (const Keyframe& kf : map.keyframes)
    DSLAM_RETURN_IF_ERROR(write_record(kf, "keyframe " + kf.id.ToString()));
  return file->Commit();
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
  const uint32_t version = static_cast<uint32_t>(ReadLe(header.data() + 8, 4));
  if (version > kMapFileVersion)
    return Status::Error(path + ": map file format version " + std::to_string(version) +
                         " is newer than this build reads (" + std::to_string(kMapFileVersion) +
                         "); use a newer enode");
  if (version == 0) return Status::Error(path + ": invalid map file format version 0");
  const uint32_t records = static_cast<uint32_t>(ReadLe(header.data() + 12, 4));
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
    const uint64_t size = ReadLe(bytes.data(), 8);
    const uint32_t crc = static_cast<uint32_t>(ReadLe(bytes.data() + 8, 4));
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

Result<std::unique_ptr<MapJournal>> MapJournal::Create(const std::string& path, uint32_t node) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::Error("cannot create " + path + ": " + std::strerror(errno));
  std::unique_ptr<MapJournal> journal(new MapJournal(path, fd, node));
  std::string header(kMapJournalMagic, sizeof(kMapJournalMagic));
  AppendLe(kMapFileVersion, 4, &header);
  AppendLe(node, 4, &header);
  DSLAM_RETURN_IF_ERROR(journal->Write(header));
  return journal;
}

MapJournal::~MapJournal() { ::close(fd_); }

Status MapJournal::Write(const std::string& bytes) {
  DSLAM_RETURN_IF_ERROR(WriteAll(fd_, bytes, path_));
  if (::fdatasync(fd_) != 0) return Status::Error("cannot sync " + path_ + ": " + std::strerror(errno));
  bytes_ += bytes.size();
  ++syncs_;
  return Status::Ok();
}

Status MapJournal::Append(const Keyframe& keyframe) {
  Result<std::string> record = EncodeRecord(keyframe, node_, "keyframe " + keyframe.id.ToString());
  if (!record.ok()) return record.status();
  return Write(*record);
}

Status MapJournal::Append(const PoseGraph& graph) {
  Result<std::string> record = EncodeRecord(graph, node_, "the pose graph");
  if (!record.ok()) return record.status();
  return Write(*record);
}

Status MapJournal::Append(const Keyframe& keyframe, const PoseGraph& graph) {
  Result<std::string> records = EncodeRecord(keyframe, node_, "keyframe " + keyframe.id.ToString());
  if (!records.ok()) return records.status();
  Result<std::string> graph_record = EncodeRecord(graph, node_, "the pose graph");
  if (!graph_record.ok()) return graph_record.status();
  // One write, one sync: torn inside, the reader drops the tail (a keyframe without the graph
  // that holds it is dropped by ReadMapWithJournal, as when the process dies between two syncs).
  *records += *graph_record;
  return Write(*records);
}

Result<MapJournalContents> ReadMapJournal(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open");
  std::string header;
  if (!ReadExactly(in, kHeaderBytes, &header) ||
      header.compare(0, sizeof(kMapJournalMagic), kMapJournalMagic, sizeof(kMapJournalMagic)) != 0)
    return Status::Error(path + ": not a dslam map journal (no DSLAMJNL header)");
  const uint32_t version = static_cast<uint32_t>(ReadLe(header.data() + 8, 4));
  if (version == 0 || version > kMapFileVersion)
    return Status::Error(path + ": map journal format version " + std::to_string(version) +
                         ", this build reads 1.." + std::to_string(kMapFileVersion));
  MapJournalContents journal;
  journal.node = static_cast<uint32_t>(ReadLe(header.data() + 12, 4));
  std::map<KeyframeId, size_t> index;
  std::string bytes;
  for (int record = 1;; ++record) {
    const std::string where = path + ": record " + std::to_string(record);
    if (!ReadExactly(in, kRecordHeaderBytes, &bytes)) {
      journal.torn_bytes = bytes.size();
      break;  // the end, or a torn record header
    }
    const uint64_t size = ReadLe(bytes.data(), 8);
    const uint32_t crc = static_cast<uint32_t>(ReadLe(bytes.data() + 8, 4));
    if (size == 0 || size > kMaxRecordBytes)
      return Status::Error(where + ": implausible length " + std::to_string(size) + " (corrupt journal)");
    if (!ReadExactly(in, size, &bytes)) {
      journal.torn_bytes = kRecordHeaderBytes + bytes.size();
      break;
    }
    if (Crc32(bytes) != crc) {
      if (in.peek() == std::char_traits<char>::eof()) {  // the last write did not finish
        journal.torn_bytes = kRecordHeaderBytes + size;
        break;
      }
      return Status::Error(where + ": CRC mismatch (corrupt journal)");
    }
    Result<Envelope> envelope = Decode(bytes);
    if (!envelope.ok()) return envelope.status().WithContext(where);
    if (auto* graph = std::get_if<PoseGraph>(&envelope->payload)) {
      if (graph->node != journal.node)
        return Status::Error(where + ": pose graph of node " + std::to_string(graph->node) +
                             " in node " + std::to_string(journal.node) + "'s journal");
      journal.pose_graph = std::move(*graph);
    } else if (auto* kf = std::get_if<Keyframe>(&envelope->payload)) {
      if (MapOwner(kf->id.node) != journal.node)
        return Status::Error(where + ": keyframe " + kf->id.ToString() + " is not of node " +
                             std::to_string(journal.node));
      if (auto it = index.find(kf->id); it != index.end()) {
        journal.keyframes[it->second] = std::move(*kf);
      } else {
        index[kf->id] = journal.keyframes.size();
        journal.keyframes.push_back(std::move(*kf));
      }
    } else {
      return Status::Error(where + ": unexpected " + std::string(MessageName(envelope->payload)) + " message");
    }
  }
  return journal;
}

Result<SavedMap> ReadMapWithJournal(const std::string& path, std::vector<std::string>* notes) {
  auto note = [notes](const std::string& line) {
    if (notes) notes->push_back(line);
  };
  const std::string journal_path = MapJournalPath(path);
  const bool have_file = std::filesystem::exists(path);
  const bool have_journal = std::filesystem::exists(journal_path);
  if (!have_file && !have_journal) return Status::Error(path + ": no such map file (and no " + journal_path + ")");
  SavedMap map;
  if (have_file) {
    Result<SavedMap> file = ReadMapFile(path);
    if (!file.ok()) return file.status();
    map = std::move(*file);
  }
  if (!have_journal) return map;
  Result<MapJournalContents> journal = ReadMapJournal(journal_path);
  if (!journal.ok()) return journal.status();
  if (have_file && journal->node != map.pose_graph.node)
    return Status::Error(journal_path + ": the journal of node " + std::to_string(journal->node) +
                         " beside node " + std::to_string(map.pose_graph.node) + "'s map file");
  if (journal->torn_bytes > 0)
    note(journal_path + ": dropped an incomplete last record (" + std::to_string(journal->torn_bytes) +
         " bytes): the node stopped while writing it");
  if (!journal->pose_graph) {
    if (!have_file) return Status::Error(journal_path + ": the journal holds no pose graph yet, and there is no map file");
    if (!journal->keyframes.empty())
      note(journal_path + ": " + std::to_string(journal->keyframes.size()) +
           " keyframe(s) without a pose graph after them: dropped");
    return map;
  }
  map.pose_graph = std::move(*journal->pose_graph);
  std::map<KeyframeId, Sim3d> poses;
  for (const PoseGraphVertex& v : map.pose_graph.vertices) poses[v.id] = v.map_from_kf;
  std::map<KeyframeId, Keyframe> merged;
  for (Keyframe& kf : map.keyframes) merged[kf.id] = std::move(kf);
  for (Keyframe& kf : journal->keyframes) merged[kf.id] = std::move(kf);
  map.keyframes.clear();
  int dropped = 0;
  for (auto& [id, kf] : merged) {
    auto pose = poses.find(id);
    if (pose == poses.end()) {
      ++dropped;
      continue;
    }
    kf.map_from_kf = pose->second;
    map.keyframes.push_back(std::move(kf));
  }
  if (dropped > 0)
    note(journal_path + ": " + std::to_string(dropped) +
         " keyframe(s) the last pose graph does not hold (written as the node stopped): dropped");
  note("map " + path + " continued from its journal: " + std::to_string(journal->keyframes.size()) +
       " keyframe record(s), " + std::to_string(map.keyframes.size()) + " keyframes in all");
  return map;
}

}  // namespace dslam::common
