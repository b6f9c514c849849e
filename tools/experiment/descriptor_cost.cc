#include "experiment/descriptor_cost.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "common/core/percentile.h"
#include "common/features/feature_extraction.h"
#include "common/wire/codec.h"
#include "common/wire/keyframe_file.h"

namespace fs = std::filesystem;

namespace dslam::tools {
namespace {

using common::DescriptorType;
using common::Result;
using common::Status;

const char* TypeName(DescriptorType t) { return t == DescriptorType::kOrb ? "ORB" : "SIFT"; }

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);  // every thread: OpenCV parallelises SIFT
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Spread SpreadOf(const std::vector<double>& v) {
  return {common::Percentile(v, 0.5), common::Percentile(v, 0.95)};
}

common::FeatureExtractionOptions FeatureOptions(DescriptorType type, int max_features) {
  common::FeatureExtractionOptions f;  // as the enode's app.cc sets them
  f.type = type;
  f.max_features = max_features;
  f.max_detections = 4 * max_features;
  return f;
}

}  // namespace

std::vector<WireVariant> DefaultWireVariants() {
  return {
      {"SIFT, 300 features, 3 bits (default)", DescriptorType::kSift, 300, 3},
      {"SIFT, 300 features, 2 bits", DescriptorType::kSift, 300, 2},
      {"SIFT, 200 features, 3 bits", DescriptorType::kSift, 200, 3},
      {"SIFT, 200 features, 2 bits", DescriptorType::kSift, 200, 2},
      {"SIFT, 300 features, 8 bits", DescriptorType::kSift, 300, 8},
      {"ORB, 300 features", DescriptorType::kOrb, 300, 8},
      {"ORB, 200 features", DescriptorType::kOrb, 200, 8},
  };
}

std::vector<std::string> KeyframeFilesIn(const std::string& dirs) {
  std::vector<std::string> files;
  std::stringstream list(dirs);
  for (std::string dir; std::getline(list, dir, ',');) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == common::kKeyframeFileExtension) files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

Result<DescriptorCostResult> MeasureDescriptorCost(const DescriptorCostOptions& o) {
  if (o.keyframe_files.empty()) return Status::Error("features: no keyframe files (.dkf)");
  if (o.repeats < 1) return Status::Error("features: repeats must be >= 1");
  const DescriptorType types[2] = {DescriptorType::kSift, DescriptorType::kOrb};
  std::vector<double> wall[2], cpu[2], count[2];
  std::vector<std::vector<double>> total(o.variants.size()), feat(o.variants.size()),
      desc(o.variants.size()), image(o.variants.size()), depth(o.variants.size()),
      mnode(o.variants.size()), peer(o.variants.size());
  DescriptorCostResult result;
  for (size_t k = 0; k < o.keyframe_files.size(); ++k) {
    Result<common::Keyframe> read = common::ReadKeyframeFile(o.keyframe_files[k]);
    if (!read.ok()) return read.status().WithContext(o.keyframe_files[k]);
    const common::Keyframe& kf = *read;
    result.width = kf.image.cols;
    result.height = kf.image.rows;
    // Timing: the two types alternate, the first one changing with keyframe and repeat.
    std::vector<double> kf_wall[2], kf_cpu[2];
    common::Keyframe with[2];
    for (int r = 0; r < o.repeats; ++r)
      for (int step = 0; step < 2; ++step) {
        const int t = (step + r + static_cast<int>(k)) % 2;
        common::Keyframe copy = kf;
        const auto wall_start = std::chrono::steady_clock::now();
        const double cpu_start = CpuSeconds();
        const Status s = common::ExtractKeyframeFeatures(FeatureOptions(types[t], o.max_features), &copy);
        const double cpu_s = CpuSeconds() - cpu_start;
        const double wall_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        if (!s.ok()) return s.WithContext(o.keyframe_files[k]);
        kf_wall[t].push_back(1e3 * wall_s);
        kf_cpu[t].push_back(1e3 * cpu_s);
        with[t] = std::move(copy);
      }
    for (int t = 0; t < 2; ++t) {
      wall[t].push_back(common::Percentile(kf_wall[t], 0.5));
      cpu[t].push_back(common::Percentile(kf_cpu[t], 0.5));
      count[t].push_back(static_cast<double>(with[t].features.size()));
    }
    // Bytes: the keyframe with each type's features, encoded as the enode sends it.
    for (size_t v = 0; v < o.variants.size(); ++v) {
      const WireVariant& variant = o.variants[v];
      const common::Keyframe wire =
          common::WithConfidentDepthOnly(with[variant.type == DescriptorType::kOrb ? 1 : 0], o.wire_confidence_t);
      common::CodecOptions codec;
      codec.depth.max_features = variant.wire_features;
      codec.depth.descriptor_bits = variant.descriptor_bits;
      auto size = common::MeasureKeyframe(1, wire, codec);
      if (!size.ok()) return size.status().WithContext(o.keyframe_files[k]);
      total[v].push_back(static_cast<double>(size->total));
      feat[v].push_back(static_cast<double>(size->features));
      desc[v].push_back(static_cast<double>(size->descriptors));
      image[v].push_back(static_cast<double>(size->image));
      depth[v].push_back(static_cast<double>(size->depth_mask + size->depth_inv_depth + size->depth_variance));
      codec.depth.features_only = true;
      auto slim = common::MeasureKeyframe(1, wire, codec);
      if (!slim.ok()) return slim.status().WithContext(o.keyframe_files[k]);
      mnode[v].push_back(static_cast<double>(slim->total));
      codec.depth.features_only = false;
      codec.depth.without_descriptors = true;
      auto to_peer = common::MeasureKeyframe(1, wire, codec);
      if (!to_peer.ok()) return to_peer.status().WithContext(o.keyframe_files[k]);
      peer[v].push_back(static_cast<double>(to_peer->total));
    }
  }
  result.keyframes = static_cast<int>(o.keyframe_files.size());
  for (int t = 0; t < 2; ++t)
    result.timings.push_back({types[t], SpreadOf(wall[t]), SpreadOf(cpu[t]), SpreadOf(count[t])});
  for (size_t v = 0; v < o.variants.size(); ++v)
    result.wire.push_back({o.variants[v], SpreadOf(total[v]), SpreadOf(feat[v]), SpreadOf(desc[v]),
                           SpreadOf(image[v]), SpreadOf(depth[v]), SpreadOf(mnode[v]),
                           SpreadOf(peer[v])});
  return result;
}

std::string FormatDescriptorCost(const DescriptorCostResult& r) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "Detection + description per keyframe (" << r.keyframes << " keyframes, " << r.width << "x"
    << r.height << "; the enode's settings: 600 features at confident depth from 2400 "
       "detections; per keyframe the median of the timed repeats, SIFT and ORB alternating):\n\n"
    << "| descriptor | wall ms median | wall ms p95 | CPU ms median | CPU ms p95 | features kept (median) |\n"
    << "|---|---|---|---|---|---|\n";
  for (const DescriptorTiming& t : r.timings)
    s << "| " << TypeName(t.type) << " | " << t.wall_ms.median << " | " << t.wall_ms.p95 << " | "
      << t.cpu_ms.median << " | " << t.cpu_ms.p95 << " | " << t.features.median << " |\n";
  s << "\nKeyframe bytes (the same keyframes, depth filtered as the enode sends it; the whole "
       "keyframe, then the two forms that go on the wire: to the mnode features only, without "
       "image and depth; to peers without descriptors; KB = 1000 bytes):\n\n"
    << "| features on the wire | total KB median | total KB p95 | features KB median | descriptors KB median | image KB median | depth KB median | to the mnode (features only) KB median | KB p95 | to peers (no descriptors) KB median | KB p95 |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const WireCost& w : r.wire)
    s << "| " << w.variant.name << " | " << w.total_bytes.median / 1e3 << " | " << w.total_bytes.p95 / 1e3
      << " | " << w.feature_bytes.median / 1e3 << " | " << w.descriptor_bytes.median / 1e3 << " | "
      << w.image_bytes.median / 1e3 << " | " << w.depth_bytes.median / 1e3 << " | "
      << w.mnode_bytes.median / 1e3 << " | " << w.mnode_bytes.p95 / 1e3 << " | "
      << w.peer_bytes.median / 1e3 << " | " << w.peer_bytes.p95 / 1e3 << " |\n";
  return s.str();
}

}  // namespace dslam::tools
