// Compression of the bulky parts of a keyframe for the wire: the grey image as JPEG or PNG
// and the semi-dense inverse depth / variance only at pixels with inv_depth > 0: inverse
// depth log-quantised, variance as the relative standard deviation sqrt(V) / D per block of
// pixels, both predicted from their coded neighbours and deflated; or, when a consumer needs
// exact values, the float values deflated. Used by common/wire's ToProto/FromProto; no
// protobuf here. Measured sizes and errors: docs/protocol.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::common {

inline constexpr int kMaxImageSide = 4096;

enum class DepthEncoding : uint32_t {
  kLogDeltaZlib = 1,        // per-pixel log variance (decoded, no longer written)
  kRelativeSigmaBlock = 2,  // log inverse depth + per-block log relative sigma
  kRawZlib = 3,             // exact float32 values (lossless)
};

struct DepthCodecOptions {
  // Bits of the log-scale inverse depth codes. Relative error of a decoded value is at most
  // ~log(max/min) / (2 * (2^bits - 1)) over the keyframe's own [min, max] range
  // (LogQuantisationRelativeError). 10 bits over a 100:1 range: 0.23 %, below the noise of
  // a semi-dense depth estimate.
  int inv_depth_bits = 10;
  // Variance travels as the relative standard deviation r = sqrt(V) / D, log-quantised on
  // variance_bits over the keyframe's [min, max] of r, one value per variance_block x
  // variance_block pixels: the largest r of the block's pixels, so a decoded variance is
  // never smaller than the original (beyond the quantisation bound) and never larger than
  // that of the block's least certain pixel. Receivers use it as a confidence, not as a
  // filter state; per-pixel variance is noise-like and cost 40 % of a keyframe (~145 KB).
  int variance_bits = 6;
  int variance_block = 4;
  // Exact float32 inverse depth and variance (DepthEncoding::kRawZlib), for consumers
  // that filter further; several times larger.
  bool lossless_depth = false;
  int png_compression = 3;  // 0..9 (OpenCV IMWRITE_PNG_COMPRESSION)
  // Keyframe images travel as JPEG of this quality (1..100); 0 sends lossless PNG. The
  // mnode matches descriptors, not pixels: the image is for inspection and display (at
  // 640x480 of the rendered scenes: q80 58 KB, q50 35 KB, q30 25 KB).
  int jpeg_quality = 50;

  // PNG image and exact depth.
  static DepthCodecOptions Lossless() {
    DepthCodecOptions o;
    o.lossless_depth = true;
    o.jpeg_quality = 0;
    return o;
  }
};

// The compressed form of one semi-dense depth map (mirrors proto SemiDenseDepth).
struct CompressedDepth {
  DepthEncoding encoding = DepthEncoding::kRelativeSigmaBlock;
  uint32_t valid_count = 0;
  std::string mask;  // zlib(bitmask)
  float inv_depth_min = 0, inv_depth_max = 0;
  uint32_t inv_depth_bits = 0;
  std::string inv_depth;  // zlib(varint zig-zag deltas)
  // kLogDeltaZlib: range of V; kRelativeSigmaBlock: range of sqrt(V) / D.
  float variance_min = 0, variance_max = 0;
  uint32_t variance_bits = 0;
  uint32_t variance_block = 0;  // kRelativeSigmaBlock only
  std::string variance;
};

// Worst-case relative error of a value in [min, max] coded on `levels` log-spaced codes:
// inv_depth uses 2^inv_depth_bits levels, variance 2^variance_bits - 1 (code 0 = zero).
double LogQuantisationRelativeError(double min, double max, int levels);

Result<std::string> EncodePng(const cv::Mat& image, int compression);
// Checks the PNG header (8-bit grey, sides in 1..kMaxImageSide) before decoding.
Result<cv::Mat> DecodePng(const std::string& png);
Result<std::string> EncodeJpeg(const cv::Mat& image, int quality);
// Reads the frame header (8-bit, one component, sides in 1..kMaxImageSide) before decoding.
Result<cv::Mat> DecodeJpeg(const std::string& jpeg);

// The features of a keyframe in columns (mirrors proto PackedFeatures); lossless.
struct CompressedFeatures {
  uint32_t count = 0;
  std::string geometry;     // zlib(byte planes of the float and int columns)
  std::string descriptors;  // zlib(descriptor bytes, component-major)
};

// `descriptor_bytes`: count x n bytes (n = 0 without descriptors), row-major.
Result<CompressedFeatures> CompressFeatures(const std::vector<Feature>& features,
                                            const std::string& descriptor_bytes);
// Fails on truncated or corrupt data, non-finite values or more than max_count features.
Status DecompressFeatures(const CompressedFeatures& in, size_t max_count, int bytes_per_descriptor,
                          std::vector<Feature>* features, std::string* descriptor_bytes);

// inv_depth and variance: CV_32FC1 of the same size; pixels with inv_depth > 0 are kept.
Result<CompressedDepth> CompressDepth(const cv::Mat& inv_depth, const cv::Mat& variance,
                                      const DepthCodecOptions& options);
// Rebuilds both maps (zeros where no depth) at width x height.
Status DecompressDepth(const CompressedDepth& in, int width, int height, cv::Mat* inv_depth,
                       cv::Mat* variance);

}  // namespace dslam::common
