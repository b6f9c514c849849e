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
  // 8 bits: 0.27 % at 4.6:1; the wire's depth noise (V < 0.01 D) is tens of times that.
  int inv_depth_bits = 8;
  // Variance travels as the relative standard deviation r = sqrt(V) / D, log-quantised on
  // variance_bits over the keyframe's [min, max] of r, one value per variance_block x
  // variance_block pixels: the largest r of the block's pixels, so a decoded variance is
  // never smaller than the original (beyond the quantisation bound) and never larger than
  // that of the block's least certain pixel. Receivers use it as a confidence, not as a
  // filter state; per-pixel variance is noise-like and cost 40 % of a keyframe (~145 KB).
  int variance_bits = 4;
  int variance_block = 8;  // in wire samples: 16x16 pixels with depth_downscale 2
  // Exact float32 inverse depth and variance (DepthEncoding::kRawZlib), for consumers
  // that filter further; several times larger.
  bool lossless_depth = false;
  int png_compression = 3;  // 0..9 (OpenCV IMWRITE_PNG_COMPRESSION)
  // Keyframe images travel as JPEG of this quality (1..100); 0 sends lossless PNG. The
  // mnode matches descriptors, not pixels: the image is for inspection and display (at
  // 640x480 of the rendered scenes: q80 58 KB, q50 35 KB, q30 25 KB; at 320x240 q50 9.4 KB,
  // q30 6.6 KB, q25 5.8 KB, q20 4.9 KB).
  int jpeg_quality = 25;
  // The image travels reduced by this factor (1 or 2, INTER_AREA) and is upsampled
  // (bilinear) to the camera size on decode: receivers show it and colour points with it.
  int image_downscale = 2;
  // The semi-dense depth travels on a grid of depth_downscale^2 blocks (1 or 2): per block
  // the inverse-variance weighted mean of the pixels consistent (2 sigma) with the most
  // certain one, with that pixel's variance; decoded at the block's top-left pixel. Peers
  // use received depth for display, PLY points and AR placement, never to filter further.
  int depth_downscale = 2;
  // At most this many features, strongest response first (0 = all). The mnode matches
  // them (ratio test, RANSAC Sim(3)); 300 still give far more than its 10 inliers.
  int max_features = 300;
  // SIFT components on 2..7 bits on a square-root scale (RootSIFT-like: fine steps for
  // the many small components) or 8 (whole bytes, exact for OpenCV's SIFT).
  int descriptor_bits = 3;
  // The keyframe travels without its image and depth maps: pose, camera and features, each
  // feature with the depth standard deviation a receiver would have read from the depth
  // this codec sends (FeatureDepthSigma over the decoded maps). The mnode's form: it
  // matches features and weighs their points by that sigma, never looks at pixels; peers
  // need the image and depth (display, PLY points, AR placement).
  bool features_only = false;
  // Features travel without descriptors (descriptor type none): the peers' form. A peer
  // places, shows and forwards the keyframes it receives and never matches them (the mnode
  // does); their descriptors were 14 of a keyframe's 38 KB.
  bool without_descriptors = false;
  // Feature pixel positions rounded to 1/64 px, 3D points to 16 significant bits
  // (1.5e-5 relative), size/angle/response to 11 bits: the low bytes then deflate to
  // almost nothing.
  bool round_feature_geometry = true;

  // PNG image, exact depth at full resolution, every feature with whole-byte descriptors.
  static DepthCodecOptions Lossless() {
    DepthCodecOptions o;
    o.lossless_depth = true;
    o.jpeg_quality = 0;
    o.image_downscale = 1;
    o.depth_downscale = 1;
    o.max_features = 0;
    o.descriptor_bits = 8;
    o.round_feature_geometry = false;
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
  uint32_t downscale = 1;  // planes at ceil(w / downscale) x ceil(h / downscale)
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

// Per-feature depth standard deviations (Feature::depth_sigma), one byte each (mirrors the
// depth_sigma fields of proto PackedFeatures): the relative sigma r = sigma / z of every
// feature with sigma > 0 and z > 0, log-quantised over the keyframe's [min, max] of r on
// codes 1..255 (worst relative error LogQuantisationRelativeError(min, max, 255): 0.9 % over
// a 100:1 range); code 0 = no sigma. Empty `codes` when no feature has one.
struct CompressedFeatureSigma {
  std::string codes;
  float min = 0, max = 0;
};
CompressedFeatureSigma CompressFeatureSigma(const std::vector<Feature>& features);
// Fails unless there is one code per feature and min, max are a finite positive range.
Status DecompressFeatureSigma(const CompressedFeatureSigma& in, std::vector<Feature>* features);

// One sample per factor x factor block (DepthCodecOptions::depth_downscale); output maps are
// ceil(w / factor) x ceil(h / factor). Blocks without depth stay 0.
void DownscaleDepth(const cv::Mat& inv_depth, const cv::Mat& variance, int factor,
                    cv::Mat* inv_depth_out, cv::Mat* variance_out);

// Rounds the low mantissa bits of the feature geometry (DepthCodecOptions::
// round_feature_geometry); the wire format is unchanged.
void RoundFeatureGeometry(std::vector<Feature>* features);

// inv_depth and variance: CV_32FC1 of the same size; pixels with inv_depth > 0 are kept.
Result<CompressedDepth> CompressDepth(const cv::Mat& inv_depth, const cv::Mat& variance,
                                      const DepthCodecOptions& options);
// Rebuilds both maps (zeros where no depth) at width x height.
Status DecompressDepth(const CompressedDepth& in, int width, int height, cv::Mat* inv_depth,
                       cv::Mat* variance);

}  // namespace dslam::common
