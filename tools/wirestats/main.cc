// dslam-wire-stats: where the bytes of a keyframe on the wire go, and what the lossy depth
// codec costs in accuracy, on real keyframes.
//   dslam-wire-stats --state-dir DIR [--originals NODE=DIR,...] [--jpeg-quality Q]
//                    [--inv-depth-bits B] [--variance-bits B]
//                    [--variance-block N] [--image-downscale F] [--depth-downscale F]
//                    [--max-features N] [--descriptor-bits B]
//                    [--round-geometry 0|1] [--lossless]
// DIR is an mnode --state-dir (DIR/keyframes/<node>/*.kf: keyframes as they arrived).
// With --originals, a node's keyframe image, inverse depth and variance are replaced by the
// enode's own (enode --write-keyframes: DIR/keyframes/<local>_{image.png,inv_depth.tiff,
// variance.tiff}), filtered like the enode's wire path (V < T * D, --confidence-t), so the
// sizes are those of a fresh encoding and the depth errors are against the true values.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/core/percentile.h"
#include "common/wire/codec.h"
#include "mnode/state/state_store.h"

namespace dslam::tools {
namespace {

struct Options {
  std::string state_dir, originals;
  double confidence_t = 0.01;
  int jpeg_quality = -1, inv_depth_bits = -1, variance_bits = -1, variance_block = -1;
  int image_downscale = -1, depth_downscale = -1, max_features = -1,
      descriptor_bits = -1, round_geometry = -1;
  bool lossless = false;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

bool LoadOriginal(const std::string& dir, common::Keyframe* kf, double t) {
  char name[32];
  std::snprintf(name, sizeof(name), "/keyframes/%06u", kf->id.local);
  const std::string base = dir + name;
  cv::Mat image = cv::imread(base + "_image.png", cv::IMREAD_UNCHANGED);
  cv::Mat d = cv::imread(base + "_inv_depth.tiff", cv::IMREAD_UNCHANGED);
  cv::Mat v = cv::imread(base + "_variance.tiff", cv::IMREAD_UNCHANGED);
  if (image.empty() || d.type() != CV_32FC1 || v.type() != CV_32FC1) return false;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      float& dv = d.at<float>(y, x);
      float& vv = v.at<float>(y, x);
      if (!(dv > 0) || (t > 0 && !(vv < t * dv))) dv = vv = 0.f;
    }
  kf->image = image;
  kf->inv_depth = d;
  kf->variance = v;
  return true;
}

int Run(const Options& o) {
  mnode::StateStore store;
  if (auto s = store.Open(o.state_dir); !s.ok()) return std::cerr << s.message() << "\n", 1;
  auto state = store.Load();
  if (!state.ok()) return std::cerr << state.message() << "\n", 1;
  std::map<uint32_t, std::string> originals;
  std::stringstream list(o.originals);
  for (std::string item; std::getline(list, item, ',');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) return std::cerr << "--originals wants NODE=DIR\n", 1;
    originals[static_cast<uint32_t>(std::stoul(item.substr(0, eq)))] = item.substr(eq + 1);
  }
  common::CodecOptions codec;
  if (o.jpeg_quality >= 0) codec.depth.jpeg_quality = o.jpeg_quality;
  if (o.inv_depth_bits > 0) codec.depth.inv_depth_bits = o.inv_depth_bits;
  if (o.variance_bits > 0) codec.depth.variance_bits = o.variance_bits;
  if (o.variance_block > 0) codec.depth.variance_block = o.variance_block;
  if (o.image_downscale > 0) codec.depth.image_downscale = o.image_downscale;
  if (o.depth_downscale > 0) codec.depth.depth_downscale = o.depth_downscale;
  if (o.max_features >= 0) codec.depth.max_features = o.max_features;
  if (o.descriptor_bits > 0) codec.depth.descriptor_bits = o.descriptor_bits;
  if (o.round_geometry >= 0) codec.depth.round_feature_geometry = o.round_geometry != 0;
  if (o.lossless) codec.depth = common::DepthCodecOptions::Lossless();

  std::vector<double> total, image, mask, inv_depth, variance, features, descriptors, pixels,
      nfeat;
  std::vector<double> d_rel_max, d_rel_rms, v_rel_max, sigma_max;
  size_t with_originals = 0;
  for (const auto& stored : state->keyframes) {
    common::Keyframe kf = *stored;
    if (auto it = originals.find(kf.id.node); it != originals.end()) {
      if (!LoadOriginal(it->second, &kf, o.confidence_t)) {
        std::cerr << "no originals for " << kf.id.ToString() << " in " << it->second << "\n";
        return 1;
      }
      ++with_originals;
    }
    auto size = common::MeasureKeyframe(kf.id.node, kf, codec);
    if (!size.ok()) return std::cerr << size.message() << "\n", 1;
    total.push_back(size->total);
    image.push_back(size->image);
    mask.push_back(size->depth_mask);
    inv_depth.push_back(size->depth_inv_depth);
    variance.push_back(size->depth_variance);
    features.push_back(size->features);
    descriptors.push_back(size->descriptors);
    pixels.push_back(cv::countNonZero(kf.inv_depth > 0));
    nfeat.push_back(kf.features.size());

    // Round trip through the wire: error of the decoded depth against what was sent.
    common::Envelope e;
    e.sender = kf.id.node;
    e.payload = kf;
    auto bytes = common::Encode(e, codec);
    auto back = bytes.ok() ? common::Decode(*bytes) : common::Result<common::Envelope>(bytes.status());
    if (!back.ok()) return std::cerr << back.message() << "\n", 1;
    const auto& got = std::get<common::Keyframe>(back->payload);
    // A decoded sample stands for its depth_downscale^2 block: compared with the block's
    // most certain original pixel (what the weighted mean is anchored to).
    const int f = std::max(1, codec.depth.lossless_depth ? 1 : codec.depth.depth_downscale);
    double dmax = 0, dsum = 0, vmax = 0, smax = 0;
    int n = 0;
    for (int y = 0; y < kf.inv_depth.rows; y += f)
      for (int x = 0; x < kf.inv_depth.cols; x += f) {
        float d0 = 0, v0 = std::numeric_limits<float>::infinity();
        for (int yy = y; yy < std::min(y + f, kf.inv_depth.rows); ++yy)
          for (int xx = x; xx < std::min(x + f, kf.inv_depth.cols); ++xx) {
            const float d = kf.inv_depth.at<float>(yy, xx), v = kf.variance.at<float>(yy, xx);
            if (d > 0 && v < v0) d0 = d, v0 = v;
          }
        if (!(d0 > 0)) continue;
        const float d1 = got.inv_depth.at<float>(y, x), v1 = got.variance.at<float>(y, x);
        const double dr = std::abs(d1 - d0) / d0;
        dmax = std::max(dmax, dr);
        dsum += dr * dr;
        if (v0 > 0) {
          vmax = std::max(vmax, std::abs(v1 - v0) / double{v0});
          smax = std::max(smax, std::abs(d1 - d0) / std::sqrt(double{v0}));
        }
        ++n;
      }
    d_rel_max.push_back(dmax);
    d_rel_rms.push_back(n ? std::sqrt(dsum / n) : 0);
    v_rel_max.push_back(vmax);
    sigma_max.push_back(smax);
  }
  std::cout << state->keyframes.size() << " keyframes (" << with_originals
            << " with the enode's original image/depth)\n"
            << "median bytes: total " << Median(total) << " (p95 " << common::Percentile(total, 0.95)
            << "), image " << Median(image) << ", depth mask " << Median(mask) << ", inv_depth "
            << Median(inv_depth) << ", variance " << Median(variance) << ", features "
            << Median(features) << " (descriptors " << Median(descriptors) << ")\n"
            << "median semi-dense pixels " << Median(pixels) << ", features " << Median(nfeat)
            << "\n"
            << "inv_depth relative error: max " << common::Percentile(d_rel_max, 1.0) << ", rms (median) "
            << Median(d_rel_rms) << "; |error| / sigma max " << common::Percentile(sigma_max, 1.0)
            << "; variance relative error max " << common::Percentile(v_rel_max, 1.0) << "\n";
  return 0;
}

}  // namespace
}  // namespace dslam::tools

int main(int argc, char** argv) {
  dslam::common::InitLogging(argv[0]);
  dslam::tools::Options o;
  dslam::common::FlagParser flags("dslam-wire-stats",
                                  "Bytes per part of the keyframes in an mnode state dir.");
  flags.Add("state-dir", &o.state_dir, "mnode --state-dir with keyframes/<node>/*.kf");
  flags.Add("originals", &o.originals, "NODE=DIR,...: enode --write-keyframes output dirs");
  flags.Add("confidence-t", &o.confidence_t, "wire depth filter V < T * D (0 = none)");
  flags.Add("jpeg-quality", &o.jpeg_quality, "override the JPEG quality (0 = PNG)");
  flags.Add("inv-depth-bits", &o.inv_depth_bits, "override the inverse depth bits");
  flags.Add("variance-bits", &o.variance_bits, "override the variance bits");
  flags.Add("variance-block", &o.variance_block, "override the variance block side");
  flags.Add("image-downscale", &o.image_downscale, "override the image downscale (1 or 2)");
  flags.Add("depth-downscale", &o.depth_downscale, "override the depth downscale (1 or 2)");
  flags.Add("max-features", &o.max_features, "override the features per keyframe (0 = all)");
  flags.Add("descriptor-bits", &o.descriptor_bits, "override the SIFT descriptor bits (2..8)");
  flags.Add("round-geometry", &o.round_geometry, "override feature geometry rounding (0 or 1)");
  flags.AddSwitch("lossless", &o.lossless, "lossless codec options");
  const auto s = flags.Parse(argc, argv);
  if (!s.ok()) return std::cerr << s.message() << "\n", 1;
  if (flags.help_requested()) return std::cout << flags.Help(), 0;
  if (o.state_dir.empty()) return std::cerr << "needs --state-dir\n", 1;
  return dslam::tools::Run(o);
}
