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
#pragma once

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

// Writes `path`.tmp, then renames: a reader never sees a partial file.
Status WriteMapFile(const SavedMap& map, const std::string& path);
// Checks the header, every record's length and CRC, decodes (and so validates) every
// record; one pose graph, unique keyframe ids, all of the pose graph's node.
Result<SavedMap> ReadMapFile(const std::string& path);

}  // namespace dslam::common
