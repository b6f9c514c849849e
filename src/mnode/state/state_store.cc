#include "mnode/state/state_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/core/file_format.h"
#include "common/core/logging.h"
#include "common/wire/codec.h"

namespace dslam::mnode {
namespace {

constexpr const char* kModule = "state";
constexpr char kKeyframeMagic[8] = {'D', 'S', 'L', 'A', 'M', 'K', 'F', '\n'};
constexpr char kPoseGraphMagic[8] = {'D', 'S', 'L', 'A', 'M', 'P', 'G', '\n'};
constexpr char kMergeMagic[8] = {'D', 'S', 'L', 'A', 'M', 'M', 'C', '\n'};
constexpr const char* kDecisionsHeader = "dslam-decisions ";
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
    if (kind == "merge")
      state->merges.emplace_back(static_cast<uint32_t>(a), static_cast<uint32_t>(b));
    else if (kind == "loop")
      state->loops.emplace_back(common::KeyframeId::FromPacked(a),
                                common::KeyframeId::FromPacked(b));
  }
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
    return common::Status::Ok();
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
  return CutTornLine(decisions);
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
    state.merge_commands.emplace_back(to, std::move(*merge));
  }
  std::ifstream in(dir_ + "/decisions.log");
  std::string header;
  std::getline(in, header);  // checked by Open
  ReadDecisions(in, &state);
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

common::Status StateStore::AppendDecision(const std::string& line) {
  std::lock_guard<std::mutex> lock(decisions_mutex_);
  const std::string path = dir_ + "/decisions.log";
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) return common::Status::Error("cannot open " + path + ": " + std::strerror(errno));
  common::Status status = common::WriteAll(fd, line + "\n", path);
  if (status.ok() && ::fsync(fd) != 0)
    status = common::Status::Error("cannot sync " + path + ": " + std::strerror(errno));
  ::close(fd);
  return status;
}

common::Status StateStore::RecordMerge(uint32_t to_node, const common::MergeCommand& command) {
  const uint32_t a = std::min(to_node, command.peer_node), b = std::max(to_node, command.peer_node);
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(decisions_mutex_);
    first = merges_recorded_.insert({a, b}).second;
  }
  if (first)
    DSLAM_RETURN_IF_ERROR(AppendDecision("merge " + std::to_string(a) + " " + std::to_string(b)));
  auto bytes = EncodeFile(kMergeMagic, command);
  if (!bytes.ok()) return bytes.status();
  return common::WriteFileAtomically(
      dir_ + "/merges/" + std::to_string(to_node) + "-" + std::to_string(command.peer_node) + ".mc",
      *bytes);
}

common::Status StateStore::RecordLoop(common::KeyframeId a, common::KeyframeId b) {
  return AppendDecision("loop " + std::to_string(a.Packed()) + " " + std::to_string(b.Packed()));
}

}  // namespace dslam::mnode
