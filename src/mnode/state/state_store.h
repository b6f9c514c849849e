// The mnode's persisted state (--state-dir DIR), so a restarted mnode (even after kill -9)
// keeps every node's keyframe database and never orders a merge or loop closure twice:
//   DIR/keyframes/<node>/<local 10 digits>.kf  one file per keyframe
//   DIR/pose_graphs/<node>.pg                  the latest pose graph of each node
//   DIR/decisions.log                          issued merges and loop closures, one a line
//   DIR/merges/<to node>-<peer node>.mc        each merge command as sent (re-delivered to
//                                              a node that connects again); a pair's two
//                                              count once its decision line is written
//   DIR/overlaps.bin                           every verified overlap between two nodes'
//                                              keyframes (points and deviations), appended
//                                              before the planner sees it: the fusion graph's
//                                              evidence, so weights, merge transforms and
//                                              their refits pool what came before a restart
// .kf/.pg/.mc files: 8-byte magic, u32 LE format version, u64 LE payload size, payload = one
// wire Envelope (common/wire/codec.h); written with common::AtomicFile
// (common/core/file_format.h), so a file is either complete or absent. decisions.log starts
// with "dslam-decisions <version>" and is append-only; a torn last line (crash mid-write) is
// ignored on load and cut off by Open, so the next decision starts a line of its own.
// A loop line carries the command's inlier count (older logs without it read as 0).
// overlaps.bin: the same 8-byte magic and u32 version, then records as the map file's
// (common::AppendCrcRecord: u64 LE payload size, u32 LE CRC-32, payload); a torn or corrupt
// tail is ignored on load and cut off by Open.
// As a KeyframeSink it runs on the input module's thread, before the mnode acknowledges.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/core/status.h"
#include "mnode/input/keyframe_sink.h"
#include "mnode/overlap_detection/overlap_detector.h"

namespace dslam::mnode {

inline constexpr uint32_t kStateFormatVersion = 1;

struct PersistedState {
  std::vector<common::KeyframePtr> keyframes;  // per node in arrival (file) order
  std::vector<std::shared_ptr<const common::PoseGraph>> pose_graphs;
  std::vector<std::pair<uint32_t, uint32_t>> merges;
  std::vector<std::pair<uint32_t, common::MergeCommand>> merge_commands;  // (to node, command)
  std::vector<std::pair<common::KeyframeId, common::KeyframeId>> loops;
  std::vector<int> loop_inliers;  // per loop: the command's inliers (0: not recorded)
  std::vector<DetectedOverlap> overlaps;  // between two nodes, in the order found
  int skipped_files = 0;  // unreadable / wrong version, logged
};

class StateStore : public KeyframeSink {
 public:
  // Creates the directories; fails on an unusable directory or a decisions log of another
  // format version.
  common::Status Open(const std::string& dir);
  common::Result<PersistedState> Load() const;

  void OnKeyframe(const common::KeyframePtr& keyframe) override;
  void OnPoseGraph(const std::shared_ptr<const common::PoseGraph>& graph) override;
  // From the overlap module's thread, when a merge is decided, before it is announced or
  // sent: the commands to both nodes, then the decision line, the commit point. A restart
  // finds the decision with both its commands, or (killed before the line) neither, and the
  // fusion graph decides the merge again.
  common::Status RecordMerge(uint32_t node_a, const common::MergeCommand& to_a, uint32_t node_b,
                             const common::MergeCommand& to_b);
  // A decided merge's command as it is sent again (a new peer address): rewritten in place.
  // A command of a pair never decided is not written.
  common::Status UpdateMergeCommand(uint32_t to_node, const common::MergeCommand& command);
  common::Status RecordLoop(common::KeyframeId a, common::KeyframeId b, int inliers = 0);
  // From the overlap module's thread, before the planner takes them: the overlaps between
  // keyframes of two different nodes (others are skipped), one write and one sync.
  common::Status RecordOverlaps(const std::vector<DetectedOverlap>& overlaps);

  uint64_t write_failures() const { return write_failures_; }

 private:
  common::Status AppendDecision(const std::string& line);
  common::Status WriteMergeCommand(uint32_t to_node, const common::MergeCommand& command);
  // Appends and syncs (decisions_mutex_ serialises every append).
  common::Status AppendDurably(const std::string& path, std::string_view bytes);
  static common::Status CutTornLine(const std::string& path);
  // overlaps.bin created with its header, or cut after its last complete record.
  static common::Status OpenOverlaps(const std::string& path);

  std::string dir_;
  std::mutex decisions_mutex_;  // serialises appends to decisions.log and overlaps.bin
  std::set<std::pair<uint32_t, uint32_t>> merges_recorded_;  // under decisions_mutex_
  // (to node, peer node) -> the peer address its .mc file holds, written by this process;
  // under decisions_mutex_.
  std::map<std::pair<uint32_t, uint32_t>, std::string> written_peer_address_;
  uint64_t write_failures_ = 0;  // input thread only
};

}  // namespace dslam::mnode
