// A node's map on disk (enode --save-map / --load-map): its keyframes (image, semi-dense
// inverse depth and variance, features, optimised poses) and its pose graph, so a restarted
// node continues its map. Versioned and self-checking:
//
//   header   8-byte magic "DSLAMMAP", uint32 format version, uint32 record count
//   record   uint64 payload length, uint32 CRC-32 of the payload, payload
//   payload  one wire Envelope (common/wire/codec.h) holding a Keyframe or the PoseGraph
//
// All integers little-endian. Keyframes are written losslessly (PNG image, float32 depth and
// variance: DepthCodecOptions::Lossless()). A truncated file, a foreign file, a corrupt
// record or a file of a newer format version is refused with a message that says which.
//
// Beside it, while a node runs, the map's write-ahead journal PATH.journal (MapJournal):
//
//   header   8-byte magic "DSLAMJNL", uint32 format version, uint32 node
//   record   as above: every keyframe, then the pose graph after it (and after every
//            optimisation), synced (a keyframe with its graph in one flush) before the
//            node sends them anywhere
//
// so a node killed mid-run (kill -9, power loss) still has every keyframe it ever sent. A
// torn last record (the process died inside a write) is dropped on reading.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::common {

inline constexpr char kMapFileMagic[8] = {'D', 'S', 'L', 'A', 'M', 'M', 'A', 'P'};
// Bumped on any change a reader of the previous version could not read.
inline constexpr uint32_t kMapFileVersion = 1;

struct SavedMap {
  std::vector<Keyframe> keyframes;
  PoseGraph pose_graph;  // pose_graph.node is the map's node
};

// Durably, with common::AtomicFile: a reader never sees a partial file.
Status WriteMapFile(const SavedMap& map, const std::string& path);
// Checks the header, every record's length and CRC, decodes (and so validates) every
// record; one pose graph, unique keyframe ids, all of the pose graph's node.
Result<SavedMap> ReadMapFile(const std::string& path);

inline constexpr char kMapJournalMagic[8] = {'D', 'S', 'L', 'A', 'M', 'J', 'N', 'L'};
inline std::string MapJournalPath(const std::string& map_path) { return map_path + ".journal"; }

// Appends to a map's journal. Not thread-safe: one writer (the optimisation thread).
class MapJournal {
 public:
  // Creates (truncates) `path` with its header, synced.
  static Result<std::unique_ptr<MapJournal>> Create(const std::string& path, uint32_t node);
  ~MapJournal();
  MapJournal(const MapJournal&) = delete;
  MapJournal& operator=(const MapJournal&) = delete;

  // Each writes one record and syncs it to disk before returning.
  Status Append(const Keyframe& keyframe);
  Status Append(const PoseGraph& graph);
  // A new keyframe and the pose graph that holds it: both records, one sync (half the disk
  // flushes of two Appends, the same guarantee once it returns).
  Status Append(const Keyframe& keyframe, const PoseGraph& graph);
  const std::string& path() const { return path_; }
  uint64_t bytes() const { return bytes_; }
  uint64_t syncs() const { return syncs_; }  // disk flushes so far, the header's included

 private:
  MapJournal(std::string path, int fd, uint32_t node) : path_(std::move(path)), fd_(fd), node_(node) {}
  Status Write(const std::string& record);
  std::string path_;
  int fd_;
  uint32_t node_;
  uint64_t bytes_ = 0;
  uint64_t syncs_ = 0;
};

struct MapJournalContents {
  uint32_t node = 0;
  std::vector<Keyframe> keyframes;       // in journal order; a later copy replaces an earlier
  std::optional<PoseGraph> pose_graph;   // the last one
  uint64_t torn_bytes = 0;               // of an incomplete last record, dropped
};
// A torn tail is not an error; a bad header, a corrupt complete record or a foreign record is.
Result<MapJournalContents> ReadMapJournal(const std::string& path);

// What a node restarts from: the map file at `path` (if there is one) updated by the
// journal beside it (if there is one; its keyframes are added, its last pose graph
// replaces the file's; keyframes get their poses from that graph, and journal keyframes the
// graph does not hold, written just before the process died, are dropped). Fails when
// neither exists. `notes` (optional) gets a line per thing worth telling the user.
Result<SavedMap> ReadMapWithJournal(const std::string& path, std::vector<std::string>* notes = nullptr);

}  // namespace dslam::common
