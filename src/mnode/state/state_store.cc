#include "mnode/state/state_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "common/core/file_format.h"
#include "common/core/logging.h"
#include "common/wire/codec.h"

namespace dslam::mnode {
namespace {

// A merge's two nodes, the smaller id first (as its decision line has them).
std::pair<uint32_t, uint32_t> MergePair(uint32_t a, uint32_t b) {
  return {std::min(a, b), std::max(a, b)};
}

constexpr const char* kModule = "state";
constexpr char kKeyframeMagic[8] = {'D', 'S', 'L', 'A', 'M', 'K', 'F', '\n'};
constexpr char kPoseGraphMagic[8] = {'D', 'S', 'L', 'A', 'M', 'P', 'G', '\n'};
constexpr char kMergeMagic[8] = {'D', 'S', 'L', 'A', 'M', 'M', 'C', '\n'};
constexpr char kOverlapsMagic[8] = {'D', 'S', 'L', 'A', 'M', 'O', 'V', '\n'};
constexpr const char* kDecisionsHeader = "dslam-decisions ";
constexpr size_t kOverlapsHeaderSize = 12;  // magic, u32 version
namespace fs = std::filesystem;

common::Result<std::string> EncodeFile(const char* magic, const common::Message& message) {
  auto payload = common::Encode(common::Envelope{common::kProtocolVersion, 0, 0, message});
  if (!payload.ok()) return payload.status();
  std::string out(magic, 8);
  common::AppendLe(kStateFormatVersion, 4, &out);
  common::AppendLe(payload->size(), 8, &out);
  out += *payload;
  return out;
}

common::Result<common::Message> DecodeFile(const std::string& path, const char* magic) {
  auto read = common::ReadWholeFile(path);
  if (!read.ok()) return read.status();
  const std::string& bytes = *read;
  if (bytes.size() < 20 ||
      common::MatchMagic(bytes, std::string_view(magic, 8)) != common::MagicMatch::kYes)
    return common::Status::Error("not a dslam state file");
  const uint64_t version = common::ReadLe(bytes.data() + 8, 4);
  if (version != kStateFormatVersion)
    return common::Status::Error("state format version " + std::to_string(version) +
                                 ", this build reads " + std::to_string(kStateFormatVersion));
  if (common::ReadLe(bytes.data() + 12, 8) != bytes.size() - 20)
    return common::Status::Error("truncated");
  auto envelope = common::Decode(std::string_view(bytes).substr(20));
  if (!envelope.ok()) return envelope.status();
  return std::move(envelope->payload);
}

// The decision lines of decisions.log after its header, into state->merges and ->loops; a
// torn last line (no newline: the process died writing it) is ignored.
void ReadDecisions(std::istream& in, PersistedState* state) {
  for (std::string line; std::getline(in, line);) {
    if (in.eof()) break;  // no newline: torn last line
    std::istringstream fields(line);
    std::string kind;
    uint64_t a = 0, b = 0;
    if (!(fields >> kind >> a >> b)) continue;
    if (kind == "merge") {
      state->merges.emplace_back(static_cast<uint32_t>(a), static_cast<uint32_t>(b));
    } else if (kind == "loop") {
      int inliers = 0;
      fields >> inliers;  // absent (0) in logs written before loop lines kept them
      state->loops.emplace_back(common::KeyframeId::FromPacked(a),
                                common::KeyframeId::FromPacked(b));
      state->loop_inliers.push_back(inliers);
    }
  }
}

void AppendDouble(double value, std::string* out) {
  uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof(bits));
  common::AppendLe(bits, 8, out);
}

// One overlaps.bin record (common::AppendCrcRecord).
void AppendOverlapRecord(const DetectedOverlap& o, std::string* out) {
  std::string p;
  common::AppendLe(o.query.Packed(), 8, &p);
  common::AppendLe(o.match.Packed(), 8, &p);
  const common::Sim3d& t = o.query_from_match;
  for (double v : {t.translation.x(), t.translation.y(), t.translation.z(), t.rotation.x(),
                   t.rotation.y(), t.rotation.z(), t.rotation.w(), t.scale})
    AppendDouble(v, &p);
  common::AppendLe(static_cast<uint32_t>(o.matches), 4, &p);
  common::AppendLe(static_cast<uint32_t>(o.inliers), 4, &p);
  AppendDouble(o.bearing_sigma_query, &p);
  AppendDouble(o.bearing_sigma_match, &p);
  const size_t n = std::min(o.points_in_query.size(), o.points_in_match.size());
  common::AppendLe(n, 4, &p);
  for (size_t k = 0; k < n; ++k) {
    for (int i = 0; i < 3; ++i) AppendDouble(o.points_in_query[k](i), &p);
    for (int i = 0; i < 3; ++i) AppendDouble(o.points_in_match[k](i), &p);
    AppendDouble(k < o.depth_sigma_query.size() ? o.depth_sigma_query[k] : 0.0, &p);
    AppendDouble(k < o.depth_sigma_match.size() ? o.depth_sigma_match[k] : 0.0, &p);
  }
  common::AppendCrcRecord(p, out);
}

// Reads a payload front to back; any read past its end fails the whole record.
class PayloadReader {
 public:
  explicit PayloadReader(std::string_view bytes) : bytes_(bytes) {}
  uint64_t Le(int size) {
    if (pos_ + size > bytes_.size()) {
      ok_ = false;
      return 0;
    }
    const uint64_t v = common::ReadLe(bytes_.data() + pos_, size);
    pos_ += size;
    return v;
  }
  double Double() {
    const uint64_t bits = Le(8);
    double v = 0;
    std::memcpy(&v, &bits, sizeof(v));
    return v;
  }
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == bytes_.size(); }

 private:
  std::string_view bytes_;
  size_t pos_ = 0;
  bool ok_ = true;
};

std::optional<DetectedOverlap> DecodeOverlap(std::string_view payload) {
  PayloadReader r(payload);
  DetectedOverlap o;
  o.query = common::KeyframeId::FromPacked(r.Le(8));
  o.match = common::KeyframeId::FromPacked(r.Le(8));
  double v[8];
  for (double& x : v) x = r.Double();
  o.query_from_match = common::Sim3d(Eigen::Quaterniond(v[6], v[3], v[4], v[5]),
                                     Eigen::Vector3d(v[0], v[1], v[2]), v[7]);
  o.matches = static_cast<int>(r.Le(4));
  o.inliers = static_cast<int>(r.Le(4));
  o.bearing_sigma_query = r.Double();
  o.bearing_sigma_match = r.Double();
  const uint64_t n = r.Le(4);
  if (!r.ok() || n > payload.size() / 64) return std::nullopt;
  for (uint64_t k = 0; k < n; ++k) {
    Eigen::Vector3d q, m;
    for (int i = 0; i < 3; ++i) q(i) = r.Double();
    for (int i = 0; i < 3; ++i) m(i) = r.Double();
    o.points_in_query.push_back(q);
    o.points_in_match.push_back(m);
    o.depth_sigma_query.push_back(r.Double());
    o.depth_sigma_match.push_back(r.Double());
  }
  if (!r.ok() || !r.at_end()) return std::nullopt;
  return o;
}

// The complete records of overlaps.bin after its header; returns the offset after the last
// of them (a torn or corrupt tail begins there).
size_t ReadOverlapRecords(std::string_view bytes, std::vector<DetectedOverlap>* out) {
  constexpr size_t kHeader = common::kCrcRecordHeaderBytes;
  size_t pos = kOverlapsHeaderSize;
  while (pos + kHeader <= bytes.size()) {
    const uint64_t size = common::ReadLe(bytes.data() + pos, 8);
    const uint64_t crc = common::ReadLe(bytes.data() + pos + 8, 4);
    if (size > bytes.size() - pos - kHeader) break;
    const std::string_view payload = bytes.substr(pos + kHeader, size);
    if (common::Crc32(payload) != crc) break;
    std::optional<DetectedOverlap> o = DecodeOverlap(payload);
    if (!o) break;
    if (out) out->push_back(std::move(*o));
    pos += kHeader + size;
  }
  return pos;
}

std::string OverlapsHeader() {
  std::string header(kOverlapsMagic, 8);
  common::AppendLe(kStateFormatVersion, 4, &header);
  return header;
}

common::Result<std::string> ReadOverlapsFile(const std::string& path) {
  auto read = common::ReadWholeFile(path);
  if (!read.ok()) return read.status();
  if (read->size() < kOverlapsHeaderSize ||
      common::MatchMagic(*read, std::string_view(kOverlapsMagic, 8)) != common::MagicMatch::kYes)
    return common::Status::Error(path + ": not a dslam overlaps file");
  const uint64_t version = common::ReadLe(read->data() + 8, 4);
  if (version != kStateFormatVersion)
    return common::Status::Error(path + ": state format version " + std::to_string(version) +
                                 ", this build reads " + std::to_string(kStateFormatVersion));
  return read;
}

}  // namespace

common::Status StateStore::Open(const std::string& dir) {
  dir_ = dir;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "keyframes", ec);
  if (!ec) fs::create_directories(fs::path(dir) / "pose_graphs", ec);
  if (!ec) fs::create_directories(fs::path(dir) / "merges", ec);
  if (ec) return common::Status::Error("--state-dir " + dir + ": " + ec.message());
  const std::string decisions = dir + "/decisions.log";
  if (!fs::exists(decisions)) {
    std::ofstream out(decisions);
    out << kDecisionsHeader << kStateFormatVersion << "\n";
    if (!out) return common::Status::Error("cannot write " + decisions);
    return OpenOverlaps(dir + "/overlaps.bin");
  }
  std::ifstream in(decisions);
  std::string header;
  std::getline(in, header);
  if (header != kDecisionsHeader + std::to_string(kStateFormatVersion))
    return common::Status::Error(decisions + ": unsupported header '" + header + "'");
  PersistedState decided;
  ReadDecisions(in, &decided);
  merges_recorded_.insert(decided.merges.begin(), decided.merges.end());
  in.close();
  DSLAM_RETURN_IF_ERROR(CutTornLine(decisions));
  return OpenOverlaps(dir + "/overlaps.bin");
}

common::Status StateStore::OpenOverlaps(const std::string& path) {
  // A state dir from before overlaps were kept has none: the file starts now.
  if (!fs::exists(path)) return common::WriteFileAtomically(path, OverlapsHeader());
  auto bytes = ReadOverlapsFile(path);
  if (!bytes.ok()) return bytes.status();
  const size_t keep = ReadOverlapRecords(*bytes, nullptr);
  if (keep == bytes->size()) return common::Status::Ok();
  DSLAM_LOG(WARNING, kModule) << path << ": dropping a torn or corrupt tail (" << bytes->size() - keep
                              << " bytes) of an earlier run";
  return common::TruncateDurably(path, keep);
}

// A torn last line (the process died writing it) would glue the next appended decision onto
// it, and reading would lose both: the file is cut after its last newline, durably, before
// anything is appended.
common::Status StateStore::CutTornLine(const std::string& path) {
  auto read = common::ReadWholeFile(path);
  if (!read.ok()) return read.status();
  const std::string& text = *read;
  if (text.empty() || text.back() == '\n') return common::Status::Ok();
  const size_t keep = text.rfind('\n') + 1;  // npos + 1 == 0: even the header is torn
  DSLAM_LOG(WARNING, kModule) << path << ": dropping a torn last line (" << text.size() - keep
                              << " bytes) of an earlier run";
  if (keep == 0)  // the header matched but has no newline
    return common::WriteFileAtomically(
        path, std::string(kDecisionsHeader) + std::to_string(kStateFormatVersion) + "\n");
  return common::TruncateDurably(path, keep);
}

common::Result<PersistedState> StateStore::Load() const {
  PersistedState state;
  std::vector<fs::path> nodes;
  for (const auto& entry : fs::directory_iterator(fs::path(dir_) / "keyframes"))
    if (entry.is_directory()) nodes.push_back(entry.path());
  std::sort(nodes.begin(), nodes.end());
  for (const fs::path& node_dir : nodes) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(node_dir))
      if (entry.path().extension() == ".kf") files.push_back(entry.path());
    std::sort(files.begin(), files.end());  // zero-padded local counters: creation order
    for (const fs::path& file : files) {
      auto message = DecodeFile(file.string(), kKeyframeMagic);
      auto* kf = message.ok() ? std::get_if<common::Keyframe>(&*message) : nullptr;
      if (!kf) {
        DSLAM_LOG(WARNING, kModule) << "skipping " << file.string() << ": "
                                    << (message.ok() ? "not a keyframe" : message.message());
        state.skipped_files++;
        continue;
      }
      state.keyframes.push_back(std::make_shared<const common::Keyframe>(std::move(*kf)));
    }
  }
  for (const auto& entry : fs::directory_iterator(fs::path(dir_) / "pose_graphs")) {
    if (entry.path().extension() != ".pg") continue;
    auto message = DecodeFile(entry.path().string(), kPoseGraphMagic);
    auto* graph = message.ok() ? std::get_if<common::PoseGraph>(&*message) : nullptr;
    if (!graph) {
      DSLAM_LOG(WARNING, kModule) << "skipping " << entry.path().string();
      state.skipped_files++;
      continue;
    }
    state.pose_graphs.push_back(std::make_shared<const common::PoseGraph>(std::move(*graph)));
  }
  {
    std::ifstream in(dir_ + "/decisions.log");
    std::string header;
    std::getline(in, header);  // checked by Open
    ReadDecisions(in, &state);
  }
  const std::set<std::pair<uint32_t, uint32_t>> decided(state.merges.begin(), state.merges.end());
  std::vector<fs::path> merge_files;
  for (const auto& entry : fs::directory_iterator(fs::path(dir_) / "merges"))
    if (entry.path().extension() == ".mc") merge_files.push_back(entry.path());
  std::sort(merge_files.begin(), merge_files.end());
  for (const fs::path& file : merge_files) {
    unsigned to = 0, peer = 0;
    auto message = DecodeFile(file.string(), kMergeMagic);
    auto* merge = message.ok() ? std::get_if<common::MergeCommand>(&*message) : nullptr;
    if (!merge || std::sscanf(file.filename().c_str(), "%u-%u.mc", &to, &peer) != 2 ||
        merge->peer_node != peer) {
      DSLAM_LOG(WARNING, kModule) << "skipping " << file.string();
      state.skipped_files++;
      continue;
    }
    if (!decided.count(MergePair(to, peer))) {
      // Written for a decision the process died before committing: decided again.
      DSLAM_LOG(WARNING, kModule) << "ignoring " << file.string()
                                  << ": its merge was not committed";
      continue;
    }
    state.merge_commands.emplace_back(to, std::move(*merge));
  }
  auto overlaps = ReadOverlapsFile(dir_ + "/overlaps.bin");
  if (!overlaps.ok()) return overlaps.status();
  ReadOverlapRecords(*overlaps, &state.overlaps);
  return state;
}

void StateStore::OnKeyframe(const common::KeyframePtr& keyframe) {
  const fs::path node_dir = fs::path(dir_) / "keyframes" / std::to_string(keyframe->id.node);
  std::error_code ec;
  fs::create_directories(node_dir, ec);
  char name[32];
  std::snprintf(name, sizeof(name), "%010u.kf", keyframe->id.local);
  auto bytes = EncodeFile(kKeyframeMagic, *keyframe);
  const common::Status status =
      bytes.ok() ? common::WriteFileAtomically((node_dir / name).string(), *bytes) : bytes.status();
  if (!status.ok()) {
    write_failures_++;
    DSLAM_LOG(ERROR, kModule) << "keyframe " << keyframe->id.ToString()
                              << " not persisted: " << status.message();
  }
}

void StateStore::OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) {
  auto bytes = EncodeFile(kPoseGraphMagic, *graph);
  const std::string path = dir_ + "/pose_graphs/" + std::to_string(graph->node) + ".pg";
  const common::Status status =
      bytes.ok() ? common::WriteFileAtomically(path, *bytes) : bytes.status();
  if (!status.ok()) {
    write_failures_++;
    DSLAM_LOG(ERROR, kModule) << "pose graph of node " << graph->node
                              << " not persisted: " << status.message();
  }
}

common::Status StateStore::AppendDurably(const std::string& path, std::string_view bytes) {
  std::lock_guard<std::mutex> lock(decisions_mutex_);
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) return common::Status::Error("cannot open " + path + ": " + std::strerror(errno));
  common::Status status = common::WriteAll(fd, bytes, path);
  if (status.ok() && ::fsync(fd) != 0)
    status = common::Status::Error("cannot sync " + path + ": " + std::strerror(errno));
  ::close(fd);
  return status;
}

common::Status StateStore::AppendDecision(const std::string& line) {
  return AppendDurably(dir_ + "/decisions.log", line + "\n");
}

common::Status StateStore::RecordOverlaps(const std::vector<DetectedOverlap>& overlaps) {
  std::string records;
  for (const DetectedOverlap& o : overlaps)
    if (!o.same_node()) AppendOverlapRecord(o, &records);
  if (records.empty()) return common::Status::Ok();
  return AppendDurably(dir_ + "/overlaps.bin", records);
}

common::Status StateStore::WriteMergeCommand(uint32_t to_node,
                                             const common::MergeCommand& command) {
  auto bytes = EncodeFile(kMergeMagic, command);
  if (!bytes.ok()) return bytes.status();
  DSLAM_RETURN_IF_ERROR(common::WriteFileAtomically(
      dir_ + "/merges/" + std::to_string(to_node) + "-" + std::to_string(command.peer_node) + ".mc",
      *bytes));
  std::lock_guard<std::mutex> lock(decisions_mutex_);
  written_peer_address_[{to_node, command.peer_node}] = command.peer_address;
  return common::Status::Ok();
}

common::Status StateStore::RecordMerge(uint32_t node_a, const common::MergeCommand& to_a,
                                       uint32_t node_b, const common::MergeCommand& to_b) {
  DSLAM_RETURN_IF_ERROR(WriteMergeCommand(node_a, to_a));
  DSLAM_RETURN_IF_ERROR(WriteMergeCommand(node_b, to_b));
  const std::pair<uint32_t, uint32_t> pair = MergePair(node_a, node_b);
  {
    std::lock_guard<std::mutex> lock(decisions_mutex_);
    if (!merges_recorded_.insert(pair).second) return common::Status::Ok();
  }
  return AppendDecision("merge " + std::to_string(pair.first) + " " + std::to_string(pair.second));
}

common::Status StateStore::UpdateMergeCommand(uint32_t to_node,
                                              const common::MergeCommand& command) {
  {
    // Only the peer address changes when a command goes out again: a command sent as it
    // was written (the first send, right after RecordMerge) is not written again.
    std::lock_guard<std::mutex> lock(decisions_mutex_);
    if (!merges_recorded_.count(MergePair(to_node, command.peer_node))) return common::Status::Ok();
    const auto written = written_peer_address_.find({to_node, command.peer_node});
    if (written != written_peer_address_.end() && written->second == command.peer_address)
      return common::Status::Ok();
  }
  return WriteMergeCommand(to_node, command);
}

common::Status StateStore::RecordLoop(common::KeyframeId a, common::KeyframeId b, int inliers) {
  return AppendDecision("loop " + std::to_string(a.Packed()) + " " + std::to_string(b.Packed()) +
                        " " + std::to_string(inliers));
}

}  // namespace dslam::mnode
