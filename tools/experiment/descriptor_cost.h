// What a keyframe descriptor choice costs, measured on real keyframes (enode
// --dump-keyframes files): the enode's detection + description time per keyframe, SIFT and
// ORB interleaved on the same keyframes (so both see the same machine load), and the
// keyframe's size on the wire under several feature/codec settings (docs/descriptors.md).
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::tools {

// One way of sending a keyframe's features: descriptor type, features kept on the wire,
// SIFT bits per component (ignored for ORB).
struct WireVariant {
  std::string name;
  common::DescriptorType type = common::DescriptorType::kSift;
  int wire_features = 300;
  int descriptor_bits = 3;
};

// The enode's defaults (SIFT, 300 features on 3 bits) and the alternatives measured.
std::vector<WireVariant> DefaultWireVariants();

struct DescriptorCostOptions {
  std::vector<std::string> keyframe_files;  // .dkf
  int repeats = 3;                          // timed extractions per keyframe and type
  int max_features = 600;                   // as the enode (enode --max-features)
  double wire_confidence_t = 0.01;          // as the enode's wire path
  std::vector<WireVariant> variants = DefaultWireVariants();
};

struct Spread {
  double median = 0, p95 = 0;
};

struct DescriptorTiming {
  common::DescriptorType type = common::DescriptorType::kSift;
  Spread wall_ms, cpu_ms;  // per keyframe (median over the repeats), over the keyframes
  Spread features;         // features kept at confident depth
};

struct WireCost {
  WireVariant variant;
  Spread total_bytes, feature_bytes, descriptor_bytes;
  Spread image_bytes, depth_bytes;  // the rest of the keyframe: JPEG, semi-dense depth
  Spread mnode_bytes;  // the keyframe as the mnode gets it: features only (no image, no depth)
  Spread peer_bytes;   // as peers get it: image, depth, features without descriptors
};

struct DescriptorCostResult {
  int keyframes = 0;
  int width = 0, height = 0;
  std::vector<DescriptorTiming> timings;  // SIFT, ORB
  std::vector<WireCost> wire;             // per variant
};

common::Result<DescriptorCostResult> MeasureDescriptorCost(const DescriptorCostOptions& options);

// Markdown tables.
std::string FormatDescriptorCost(const DescriptorCostResult& result);

// The .dkf files of the folders in `dirs` (comma separated), sorted.
std::vector<std::string> KeyframeFilesIn(const std::string& dirs);

}  // namespace dslam::tools
