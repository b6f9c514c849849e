// Recall of the mnode's map-overlap test over viewpoint, roll and scale (issue 16,
// docs/backend.md "Overlap recall benchmark"). Keyframe pairs are rendered from the
// synthetic table scene (tools/render) with exact geometry:
//   - shared pairs: a reference view of a table region and a second view of the same region
//     from a known viewpoint-angle difference (0-90 deg), roll (0-180 deg) and distance
//     ratio (0.5-2x); the shared surface fraction is measured by reprojecting every
//     sampled pixel of one view into the other through the ground-truth depth of both
//     (occlusion included);
//   - disjoint pairs: views of another scene (other boxes, other textures), and views of one
//     scene that share nothing: no sampled surface point of either view falls inside the
//     other's image, even with occlusion ignored and a margin around the image.
// Each view becomes a keyframe as an enode sends it (sensor noise, ground-truth inverse
// depth at high-gradient pixels in an arbitrary per-keyframe scale, SIFT features at
// confident depth, then the wire encoding and decoding) and each pair goes through the
// mnode's OverlapDetector with its default options: one keyframe in node 1's database, the
// other one processed as node 2's query. Deterministic for a seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"
#include "common/features/feature_extraction.h"
#include "common/geometry/rigid3.h"
#include "common/wire/codec.h"
#include "mnode/overlap_detection/overlap_detector.h"

namespace dslam::tools {

inline common::CodecOptions MnodeWireCodec() {
  common::CodecOptions codec;
  codec.depth.features_only = true;
  return codec;
}

struct RecallBenchmarkOptions {
  int shared_pairs = 600;
  int disjoint_pairs = 1000;  // of each kind: other scene, same scene
  int views_per_reference = 5;  // second views per reference view (one per angle bin)
  uint32_t seed = 1;           // scene seeds `seed` and `seed + 1000`, sampling, noise
  int threads = 2;
  double min_shared = 0.3;     // pairs below this shared fraction are reported apart
  std::string texture_dir;     // photographs as textures (disjoint pairs may then repeat one)
  // Semi-dense depth: pixels whose grey gradient (central differences) reaches this,
  // as the enode's stereo (EpipolarStereoOptions::min_gradient).
  double min_gradient = 6.0;
  double relative_depth_sigma = 0.02;  // sqrt(V) / D written with the ground-truth depth
  // The enode's features (enode --max-features 600, 4x detections) and wire encoding.
  common::FeatureExtractionOptions features = DefaultFeatures();
  // As the enode sends keyframes to the mnode: features only, no image and depth.
  common::CodecOptions codec = MnodeWireCodec();
  double noise_sigma = 1.0;  // sensor read noise, grey levels
  mnode::OverlapDetectorOptions detector = DefaultDetector();

  static common::FeatureExtractionOptions DefaultFeatures();
  static mnode::OverlapDetectorOptions DefaultDetector();
  common::Status Check() const;
};

enum class PairKind { kShared, kDisjointOtherScene, kDisjointSameScene };
const char* PairKindName(PairKind kind);

struct RecallView {
  int scene = 0;  // 0 or 1
  common::Rigid3d world_from_cam;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  // table point on the optical axis
  double distance_m = 0;                            // camera centre to target
  double depth_scale = 1;  // keyframe coordinates = metric / depth_scale (monocular scale)
  size_t wire_bytes = 0;   // the keyframe's encoded envelope
  int features = 0;        // features the mnode received
};

struct RecallPair {
  PairKind kind = PairKind::kShared;
  int view_a = 0, view_b = 0;  // a: in the database (node 1), b: the query (node 2)
  // Shared pairs: b's viewing direction against a's (deg), roll about the optical axis
  // after the direction change (0..180 deg), distance ratio b / a.
  double angle_deg = 0, roll_deg = 0, distance_ratio = 1;
  // Fraction of a's sampled surface pixels that b sees, and of b's that a sees.
  double shared_ab = 0, shared_ba = 0;
  // The larger one: the fraction of the narrower view that the other also sees.
  double Shared() const { return shared_ab > shared_ba ? shared_ab : shared_ba; }
  bool detected = false;
  int matches = 0, inliers = 0;  // of the best detected overlap
  // Detected: the estimated Sim(3) against the truth (translation relative to the
  // query's median feature depth).
  double rotation_error_deg = 0, translation_error_rel = 0;
};

struct RecallBenchmarkResult {
  std::vector<RecallView> views;
  std::vector<RecallPair> pairs;
  double render_s = 0, match_s = 0;  // wall time of both stages
};

common::Result<RecallBenchmarkResult> RunRecallBenchmark(const RecallBenchmarkOptions& options);

// Bins of the report.
inline const std::vector<double> kRecallAngleEdgesDeg = {0, 15, 30, 45, 60, 90};
inline const std::vector<double> kRecallRatioEdges = {0.5, 0.75, 1.0 / 0.75, 2.0};
inline const std::vector<double> kRecallRollEdgesDeg = {0, 30, 60, 90, 120, 150, 180};
// Index of the bin holding v (edges increasing; the last bin includes its upper edge);
// -1 outside.
int RecallBin(const std::vector<double>& edges, double v);

struct RecallCount {
  int pairs = 0, detected = 0;
  double Recall() const { return pairs > 0 ? static_cast<double>(detected) / pairs : 0.0; }
};

struct RecallTable {
  // Shared pairs with Shared() >= min_shared.
  std::vector<std::vector<RecallCount>> angle_ratio;  // [angle bin][ratio bin]
  std::vector<RecallCount> angle;                     // [angle bin]
  std::vector<std::vector<RecallCount>> roll_angle;   // [roll bin][0-30, 30-60, 60-90 deg]
  RecallCount up_to_30_deg, from_30_to_60_deg;
  RecallCount low_shared;  // shared pairs below min_shared
  // Detected shared pairs whose Sim(3) is off by more than 5 deg or 5 % of the depth.
  int wrong_transforms = 0;
  RecallCount disjoint_other_scene, disjoint_same_scene;  // detected = false positives
};

RecallTable TabulateRecall(const RecallBenchmarkResult& result, double min_shared);

// The markdown report (tables, bars, sizes, timings).
std::string FormatRecallReport(const RecallBenchmarkResult& result,
                               const RecallBenchmarkOptions& options);

// Keyframe pairs along two of dslam-render's sequences (same scene seed): a view of each
// every `step_s` seconds, made into keyframes as above (ideal depth, the enode's features,
// the wire), and every pair that shares surface through the mnode's test. Whether two
// paths can merge at all with the features the mnode gets, whatever the enodes' depth.
struct SequencePairOptions {
  std::string sequence_a, sequence_b;  // a: the database (node 1), b: the queries (node 2)
  double seconds = 10.0;
  double step_s = 0.5;
  double true_match_m = 0.01;  // a match is true when its two 3D points are this close
  common::Status Check() const;
};

struct SequencePairRow {
  double t_a = 0, t_b = 0;
  int features_a = 0, features_b = 0;  // what the mnode received of each
  // Ratio-test matches of b's descriptors to a's (brute force, the database's ratio), and
  // how many of them join two points within true_match_m of each other in the world.
  int ratio_matches = 0, true_matches = 0;
  RecallPair decision;  // shared fractions, detected, inliers, transform errors
};

common::Result<std::vector<SequencePairRow>> RunSequencePairs(const SequencePairOptions& pairs,
                                                              const RecallBenchmarkOptions& options);

std::string FormatSequencePairs(const std::vector<SequencePairRow>& rows, const SequencePairOptions& pairs,
                                const RecallBenchmarkOptions& options);

}  // namespace dslam::tools
