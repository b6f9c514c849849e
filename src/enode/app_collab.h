// The collaborative and AR parts of an enode run's outputs (app.cc calls these once the
// pipeline has stopped): keyframes.tum with the peers' keyframes in this node's frame,
// own_keyframes.tum, and the headless AR frames.
#pragma once

#include <string>

#include "common/core/status.h"
#include "common/io/sequence_reader.h"
#include "enode/collab/collab_hub.h"
#include "enode/pipeline/outputs.h"
#include "enode/pipeline/run_recorder.h"

namespace dslam::enode {

// own_keyframes.tum (this node's keyframes), peer_keyframes.tum (the merged peers' keyframes
// in this node's frame, empty before a merge) and keyframes.tum (both).
// The collaboration figures of stats.json: bytes on the wire, merges, peer keyframes, edges
// between merged maps and how far the merges moved since their decisions.
void SummariseCollab(const CollabHub& hub, double elapsed_s, RunSummary* summary);

common::Status WriteMergedKeyframes(const RunSnapshot& snapshot, const CollabHub& hub,
                                    const std::string& out_dir);

// Re-reads the sequence and writes every tracked frame with the map's virtual objects
// (own and merged) drawn at their final poses, to `ar_dir` (see enode/ar/ar_output.h).
// Headless AR frames are rendered after the replay, with the final map: objects that
// arrived by merging late show in every frame.
common::Status WriteArFrames(const RunSnapshot& snapshot, const CollabHub& hub,
                             const common::SequenceOptions& sequence,
                             const common::PinholeCamera& input_camera, const std::string& ar_dir);

}  // namespace dslam::enode
