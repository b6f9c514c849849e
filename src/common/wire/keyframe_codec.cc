#include "common/wire/keyframe_codec.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace dslam::common {
namespace {

Result<std::string> Deflate(const std::string& raw) {
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::string out(size, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(out.data()), &size,
                           reinterpret_cast<const Bytef*>(raw.data()),
                           static_cast<uLong>(raw.size()), 6);
  if (rc != Z_OK) return Status::Error("zlib compress failed (" + std::to_string(rc) + ")");
  out.resize(size);
  return out;
}

// Inflates at most `max_bytes`; anything longer is an error (no zip bombs).
Result<std::string> Inflate(const std::string& packed, size_t max_bytes, const char* what) {
  std::string out(max_bytes, '\0');
  uLongf size = static_cast<uLongf>(max_bytes);
  if (max_bytes == 0) return std::string();
  const int rc = uncompress(reinterpret_cast<Bytef*>(out.data()), &size,
                            reinterpret_cast<const Bytef*>(packed.data()),
                            static_cast<uLong>(packed.size()));
  if (rc != Z_OK) {
    return Status::Error(std::string(what) + ": zlib inflate failed (" +
                         (rc == Z_BUF_ERROR ? "too long or truncated" : "corrupt") + ")");
  }
  out.resize(size);
  return out;
}

void PutVarint(uint32_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

bool GetVarint(const std::string& in, size_t* pos, uint32_t* v) {
  uint32_t result = 0;
  for (int shift = 0; shift <= 28; shift += 7) {
    if (*pos >= in.size()) return false;
    const uint8_t byte = static_cast<uint8_t>(in[(*pos)++]);
    result |= static_cast<uint32_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) {
      *v = result;
      return true;
    }
  }
  return false;
}

// Residuals against a LOCO-I style predictor over the already coded neighbours (left, up,
// up-left), falling back to the previous code in raster order. `codes` holds one code per
// pixel, -1 where there is no depth; residuals are zig-zag varints in raster order.
int64_t Predict(const std::vector<int32_t>& codes, int w, int x, int y, int64_t previous) {
  const size_t i = static_cast<size_t>(y) * w + x;
  const int32_t l = x > 0 ? codes[i - 1] : -1;
  const int32_t u = y > 0 ? codes[i - w] : -1;
  const int32_t ul = x > 0 && y > 0 ? codes[i - w - 1] : -1;
  if (l >= 0 && u >= 0 && ul >= 0) {
    if (ul >= std::max(l, u)) return std::min(l, u);
    if (ul <= std::min(l, u)) return std::max(l, u);
    return int64_t{l} + u - ul;
  }
  if (l >= 0 && u >= 0) return (int64_t{l} + u) / 2;
  if (u >= 0) return u;
  if (l >= 0) return l;
  return previous;
}

std::string ResidualCode(const std::vector<int32_t>& codes, int w, int h) {
  std::string out;
  int64_t previous = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int32_t c = codes[static_cast<size_t>(y) * w + x];
      if (c < 0) continue;
      const int64_t d = c - Predict(codes, w, x, y, previous);
      previous = c;
      PutVarint(static_cast<uint32_t>(d >= 0 ? 2 * d : -2 * d - 1), &out);
    }
  }
  return out;
}

// `codes` arrives with 0 at pixels with depth and -1 elsewhere; fills in the codes.
Status ResidualDecode(const std::string& raw, int w, int h, uint32_t max_code,
                      std::vector<int32_t>* codes, const char* what) {
  size_t pos = 0;
  int64_t previous = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int32_t& c = (*codes)[static_cast<size_t>(y) * w + x];
      if (c < 0) continue;
      uint32_t z = 0;
      if (!GetVarint(raw, &pos, &z)) return Status::Error(std::string(what) + ": truncated codes");
      const int64_t d = (z & 1) ? -static_cast<int64_t>(z >> 1) - 1 : static_cast<int64_t>(z >> 1);
      const int64_t value = Predict(*codes, w, x, y, previous) + d;
      if (value < 0 || value > max_code)
        return Status::Error(std::string(what) + ": code out of range");
      c = static_cast<int32_t>(value);
      previous = value;
    }
  }
  if (pos != raw.size()) return Status::Error(std::string(what) + ": trailing bytes");
  return Status::Ok();
}

// Codes [first_code, first_code + steps] span [min, max] in log scale.
uint32_t LogCode(double v, double log_min, double log_range, uint32_t steps) {
  if (log_range <= 0) return 0;
  const double t = (std::log(v) - log_min) / log_range;
  return static_cast<uint32_t>(std::lround(std::clamp(t, 0.0, 1.0) * steps));
}

double LogValue(uint32_t code, double log_min, double log_range, uint32_t steps) {
  if (log_range <= 0 || steps == 0) return std::exp(log_min);
  return std::exp(log_min + log_range * code / steps);
}

bool FiniteRange(float lo, float hi) {
  return std::isfinite(lo) && std::isfinite(hi) && lo > 0.f && lo <= hi;
}

}  // namespace

double LogQuantisationRelativeError(double min, double max, int levels) {
  if (levels < 2 || max <= min) return 0.0;
  return std::expm1(std::log(max / min) / (2.0 * (levels - 1)));
}

Result<std::string> EncodePng(const cv::Mat& image, int compression) {
  if (image.empty() || image.type() != CV_8UC1)
    return Status::Error("keyframe image must be a non-empty CV_8UC1 image");
  if (image.cols > kMaxImageSide || image.rows > kMaxImageSide)
    return Status::Error("keyframe image larger than " + std::to_string(kMaxImageSide));
  std::vector<uchar> buffer;
  try {
    if (!cv::imencode(".png", image, buffer, {cv::IMWRITE_PNG_COMPRESSION, compression}))
      return Status::Error("PNG encoding failed");
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("PNG encoding failed: ") + e.what());
  }
  return std::string(buffer.begin(), buffer.end());
}

Result<std::string> EncodeJpeg(const cv::Mat& image, int quality) {
  if (image.empty() || image.type() != CV_8UC1) return Status::Error("image is not 8-bit grey");
  if (quality < 1 || quality > 100) return Status::Error("JPEG quality must be 1..100");
  std::vector<uchar> bytes;
  if (!cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality}))
    return Status::Error("JPEG encoding failed");
  return std::string(bytes.begin(), bytes.end());
}

Result<cv::Mat> DecodeJpeg(const std::string& jpeg) {
  const auto* p = reinterpret_cast<const uint8_t*>(jpeg.data());
  if (jpeg.size() < 4 || p[0] != 0xff || p[1] != 0xd8) return Status::Error("image is not a JPEG");
  // Walk the markers to the frame header (SOF0..SOF3) and check its size first.
  size_t at = 2;
  uint32_t width = 0, height = 0, components = 0, precision = 0;
  while (at + 4 <= jpeg.size()) {
    if (p[at] != 0xff) return Status::Error("JPEG marker structure is corrupt");
    const uint8_t marker = p[at + 1];
    const size_t length = (size_t{p[at + 2]} << 8) | p[at + 3];
    if (length < 2 || at + 2 + length > jpeg.size()) return Status::Error("JPEG segment is truncated");
    if (marker >= 0xc0 && marker <= 0xc3) {
      if (length < 8) return Status::Error("JPEG frame header is truncated");
      precision = p[at + 4];
      height = (uint32_t{p[at + 5]} << 8) | p[at + 6];
      width = (uint32_t{p[at + 7]} << 8) | p[at + 8];
      components = p[at + 9];
      break;
    }
    at += 2 + length;
  }
  if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide)
    return Status::Error("JPEG size " + std::to_string(width) + "x" + std::to_string(height) +
                         " outside 1.." + std::to_string(kMaxImageSide));
  if (precision != 8 || components != 1) return Status::Error("JPEG is not 8-bit grey");
  cv::Mat image;
  try {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(jpeg.size()), CV_8UC1, const_cast<char*>(jpeg.data())),
                         cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("JPEG decoding failed: ") + e.what());
  }
  if (image.empty() || image.cols != static_cast<int>(width) || image.rows != static_cast<int>(height))
    return Status::Error("JPEG decoding failed (corrupt data)");
  return image;
}

Result<cv::Mat> DecodePng(const std::string& png) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (png.size() < 33 || png.compare(0, 8, reinterpret_cast<const char*>(kSignature), 8) != 0 ||
      png.compare(12, 4, "IHDR") != 0) {
    return Status::Error("image is not a PNG");
  }
  auto be32 = [&](size_t at) {
    const auto* p = reinterpret_cast<const uint8_t*>(png.data() + at);
    return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
  };
  const uint32_t width = be32(16), height = be32(20);
  const uint8_t bit_depth = static_cast<uint8_t>(png[24]);
  const uint8_t colour_type = static_cast<uint8_t>(png[25]);
  if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return Status::Error("PNG size " + std::to_string(width) + "x" + std::to_string(height) +
                         " outside 1.." + std::to_string(kMaxImageSide));
  }
  if (bit_depth != 8 || colour_type != 0) return Status::Error("PNG is not 8-bit grey");
  cv::Mat image;
  try {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1,
                                 const_cast<char*>(png.data())),
                         cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("PNG decoding failed: ") + e.what());
  }
  if (image.empty() || image.type() != CV_8UC1 || image.cols != static_cast<int>(width) ||
      image.rows != static_cast<int>(height)) {
    return Status::Error("PNG decoding failed (corrupt data)");
  }
  return image;
}

Result<CompressedDepth> CompressDepth(const cv::Mat& inv_depth, const cv::Mat& variance,
                                      const DepthCodecOptions& options) {
  if (inv_depth.type() != CV_32FC1 || variance.type() != CV_32FC1 ||
      inv_depth.size() != variance.size()) {
    return Status::Error("inv_depth and variance must be CV_32FC1 of the same size");
  }
  if (options.inv_depth_bits < 1 || options.inv_depth_bits > 16 || options.variance_bits < 2 ||
      options.variance_bits > 16) {
    return Status::Error("depth codec bits must be in 1..16 (variance 2..16)");
  }
  const int w = inv_depth.cols, h = inv_depth.rows;
  std::string mask((static_cast<size_t>(w) * h + 7) / 8, '\0');
  std::vector<float> depths, variances;
  float d_min = std::numeric_limits<float>::max(), d_max = 0.f;
  float v_min = std::numeric_limits<float>::max(), v_max = 0.f;
  for (int y = 0; y < h; ++y) {
    const float* d_row = inv_depth.ptr<float>(y);
    const float* v_row = variance.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const float d = d_row[x], v = v_row[x];
      if (!(d > 0.f)) continue;
      if (!std::isfinite(d) || !std::isfinite(v) || v < 0.f)
        return Status::Error("non-finite or negative depth/variance at a semi-dense pixel");
      const size_t i = static_cast<size_t>(y) * w + x;
      mask[i / 8] = static_cast<char>(mask[i / 8] | (1 << (i % 8)));
      depths.push_back(d);
      variances.push_back(v);
      d_min = std::min(d_min, d);
      d_max = std::max(d_max, d);
      if (v > 0.f) {
        v_min = std::min(v_min, v);
        v_max = std::max(v_max, v);
      }
    }
  }
  CompressedDepth out;
  out.valid_count = static_cast<uint32_t>(depths.size());
  out.inv_depth_bits = options.inv_depth_bits;
  out.variance_bits = options.variance_bits;
  if (depths.empty()) return out;
  if (v_max == 0.f) v_min = v_max = 1.f;  // every variance is an exact zero
  out.inv_depth_min = d_min;
  out.inv_depth_max = d_max;
  out.variance_min = v_min;
  out.variance_max = v_max;

  const uint32_t d_steps = (1u << options.inv_depth_bits) - 1;
  const uint32_t v_steps = (1u << options.variance_bits) - 2;  // code 0 = exact zero
  const double d_log_min = std::log(double{d_min}), d_range = std::log(double{d_max}) - d_log_min;
  const double v_log_min = std::log(double{v_min}), v_range = std::log(double{v_max}) - v_log_min;
  std::vector<int32_t> d_codes(static_cast<size_t>(w) * h, -1), v_codes(d_codes.size(), -1);
  size_t k = 0;
  for (size_t i = 0; i < d_codes.size(); ++i) {
    if (!(mask[i / 8] & (1 << (i % 8)))) continue;
    d_codes[i] = static_cast<int32_t>(LogCode(depths[k], d_log_min, d_range, d_steps));
    v_codes[i] = variances[k] > 0.f
                     ? static_cast<int32_t>(1 + LogCode(variances[k], v_log_min, v_range, v_steps))
                     : 0;
    ++k;
  }
  auto mask_z = Deflate(mask);
  auto d_z = Deflate(ResidualCode(d_codes, w, h));
  auto v_z = Deflate(ResidualCode(v_codes, w, h));
  if (!mask_z.ok() || !d_z.ok() || !v_z.ok()) return Status::Error("depth compression failed");
  out.mask = std::move(mask_z).value();
  out.inv_depth = std::move(d_z).value();
  out.variance = std::move(v_z).value();
  return out;
}

Status DecompressDepth(const CompressedDepth& in, int width, int height, cv::Mat* inv_depth,
                       cv::Mat* variance) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide)
    return Status::Error("depth size outside 1.." + std::to_string(kMaxImageSide));
  *inv_depth = cv::Mat::zeros(height, width, CV_32FC1);
  *variance = cv::Mat::zeros(height, width, CV_32FC1);
  const size_t pixels = static_cast<size_t>(width) * height;
  if (in.valid_count == 0) return Status::Ok();
  if (in.valid_count > pixels) return Status::Error("depth valid_count larger than the image");
  if (in.inv_depth_bits < 1 || in.inv_depth_bits > 16 || in.variance_bits < 2 ||
      in.variance_bits > 16) {
    return Status::Error("depth code bits outside 1..16");
  }
  if (!FiniteRange(in.inv_depth_min, in.inv_depth_max) ||
      !FiniteRange(in.variance_min, in.variance_max)) {
    return Status::Error("depth value range is not finite, positive and ordered");
  }
  auto mask = Inflate(in.mask, (pixels + 7) / 8, "depth mask");
  if (!mask.ok()) return mask.status();
  if (mask->size() != (pixels + 7) / 8) return Status::Error("depth mask has the wrong size");
  const size_t max_code_bytes = static_cast<size_t>(in.valid_count) * 3;
  auto d_raw = Inflate(in.inv_depth, max_code_bytes, "inv_depth codes");
  if (!d_raw.ok()) return d_raw.status();
  auto v_raw = Inflate(in.variance, max_code_bytes, "variance codes");
  if (!v_raw.ok()) return v_raw.status();
  const uint32_t d_steps = (1u << in.inv_depth_bits) - 1;
  const uint32_t v_steps = (1u << in.variance_bits) - 2;
  std::vector<int32_t> d_codes(pixels, -1);
  size_t k = 0;
  for (size_t i = 0; i < pixels; ++i) {
    if (!((*mask)[i / 8] & (1 << (i % 8)))) continue;
    d_codes[i] = 0;
    ++k;
  }
  if (k != in.valid_count) return Status::Error("depth mask does not have valid_count pixels");
  std::vector<int32_t> v_codes = d_codes;
  DSLAM_RETURN_IF_ERROR(ResidualDecode(*d_raw, width, height, d_steps, &d_codes, "inv_depth"));
  DSLAM_RETURN_IF_ERROR(
      ResidualDecode(*v_raw, width, height, v_steps + 1, &v_codes, "variance"));

  const double d_log_min = std::log(double{in.inv_depth_min});
  const double d_range = std::log(double{in.inv_depth_max}) - d_log_min;
  const double v_log_min = std::log(double{in.variance_min});
  const double v_range = std::log(double{in.variance_max}) - v_log_min;
  for (size_t i = 0; i < pixels; ++i) {
    if (d_codes[i] < 0) continue;
    const int y = static_cast<int>(i / width), x = static_cast<int>(i % width);
    inv_depth->at<float>(y, x) = static_cast<float>(
        LogValue(static_cast<uint32_t>(d_codes[i]), d_log_min, d_range, d_steps));
    const int32_t vc = v_codes[i];
    variance->at<float>(y, x) =
        vc == 0 ? 0.f
                : static_cast<float>(LogValue(static_cast<uint32_t>(vc - 1), v_log_min, v_range,
                                              v_steps));
  }
  return Status::Ok();
}

}  // namespace dslam::common
