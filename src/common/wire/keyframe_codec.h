// Compression of the bulky parts of a keyframe for the wire: the grey image as PNG and the
// semi-dense inverse depth / variance only at pixels with inv_depth > 0, log-quantised,
// delta coded and deflated. Used by common/wire's ToProto/FromProto; no protobuf here.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::common {

inline constexpr int kMaxImageSide = 4096;

struct DepthCodecOptions {
  // Bits of the log-scale codes. Relative error of a decoded value is at most
  // ~log(max/min) / (2 * (2^bits - 1)) over the keyframe's own [min, max] range
  // (LogQuantisationRelativeError). 10 bits over a 100:1 range: 0.23 %, far below the
  // noise of a semi-dense depth estimate; variance is only a weight (8 bits: ~1 %).
  int inv_depth_bits = 10;
  int variance_bits = 8;
  int png_compression = 3;  // 0..9 (OpenCV IMWRITE_PNG_COMPRESSION)
  // Keyframe images travel as JPEG of this quality (1..100); 0 sends lossless PNG. The
  // mnode matches descriptors, not pixels: the image is for inspection and display.
  int jpeg_quality = 80;
};

// The compressed form of one semi-dense depth map (mirrors proto SemiDenseDepth).
struct CompressedDepth {
  uint32_t valid_count = 0;
  std::string mask;  // zlib(bitmask)
  float inv_depth_min = 0, inv_depth_max = 0;
  uint32_t inv_depth_bits = 0;
  std::string inv_depth;  // zlib(varint zig-zag deltas)
  float variance_min = 0, variance_max = 0;
  uint32_t variance_bits = 0;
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

// inv_depth and variance: CV_32FC1 of the same size; pixels with inv_depth > 0 are kept.
Result<CompressedDepth> CompressDepth(const cv::Mat& inv_depth, const cv::Mat& variance,
                                      const DepthCodecOptions& options);
// Rebuilds both maps (zeros where no depth) at width x height.
Status DecompressDepth(const CompressedDepth& in, int width, int height, cv::Mat* inv_depth,
                       cv::Mat* variance);

}  // namespace dslam::common
