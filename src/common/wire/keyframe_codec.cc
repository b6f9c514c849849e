#include "common/wire/keyframe_codec.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "common/core/logging.h"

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

namespace {

// Float32 values, little-endian, byte planes (all first bytes, then all second bytes, ...):
// neighbouring values share their high bytes, which zlib then finds.
std::string ShuffleFloats(const std::vector<float>& values) {
  std::string out(values.size() * 4, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, &values[i], 4);
    for (int b = 0; b < 4; ++b) out[b * values.size() + i] = static_cast<char>(bits >> (8 * b));
  }
  return out;
}

Status UnshuffleFloats(const std::string& raw, size_t n, std::vector<float>* values,
                       const char* what) {
  if (raw.size() != n * 4) return Status::Error(std::string(what) + ": wrong number of values");
  values->resize(n);
  for (size_t i = 0; i < n; ++i) {
    uint32_t bits = 0;
    for (int b = 0; b < 4; ++b)
      bits |= uint32_t{static_cast<uint8_t>(raw[b * n + i])} << (8 * b);
    std::memcpy(&(*values)[i], &bits, 4);
  }
  return Status::Ok();
}

bool MaskBit(const std::string& mask, size_t i) { return mask[i / 8] & (1 << (i % 8)); }

// Rounds to `bits` significant bits (of float's 24).
float RoundMantissa(float v, int bits) {
  if (!std::isfinite(v) || v == 0.f) return v;
  int e = 0;
  const float m = std::frexp(v, &e);  // v = m * 2^e, 0.5 <= |m| < 1
  return std::ldexp(std::round(std::ldexp(m, bits)), e - bits);
}

}  // namespace

void DownscaleDepth(const cv::Mat& inv_depth, const cv::Mat& variance, int factor,
                    cv::Mat* inv_depth_out, cv::Mat* variance_out) {
  CHECK(factor >= 1 && inv_depth.type() == CV_32FC1 && variance.type() == CV_32FC1 &&
        inv_depth.size() == variance.size());
  const int w = (inv_depth.cols + factor - 1) / factor, h = (inv_depth.rows + factor - 1) / factor;
  *inv_depth_out = cv::Mat::zeros(h, w, CV_32FC1);
  *variance_out = cv::Mat::zeros(h, w, CV_32FC1);
  for (int by = 0; by < h; ++by)
    for (int bx = 0; bx < w; ++bx) {
      const int y1 = std::min(inv_depth.rows, (by + 1) * factor);
      const int x1 = std::min(inv_depth.cols, (bx + 1) * factor);
      // The most certain pixel, then the mean of the pixels within 2 sigma of it.
      float best_d = 0.f, best_v = std::numeric_limits<float>::infinity();
      for (int y = by * factor; y < y1; ++y)
        for (int x = bx * factor; x < x1; ++x) {
          const float d = inv_depth.at<float>(y, x), v = variance.at<float>(y, x);
          if (d > 0.f && v < best_v) best_d = d, best_v = v;
        }
      if (!(best_d > 0.f)) continue;
      double sum_w = 0, sum_wd = 0;
      for (int y = by * factor; y < y1; ++y)
        for (int x = bx * factor; x < x1; ++x) {
          const float d = inv_depth.at<float>(y, x), v = variance.at<float>(y, x);
          if (!(d > 0.f)) continue;
          const double diff = double{d} - best_d;
          if (diff * diff > 4.0 * (double{v} + best_v) && d != best_d) continue;
          const double weight = 1.0 / std::max(double{v}, 1e-12);
          sum_w += weight;
          sum_wd += weight * d;
        }
      inv_depth_out->at<float>(by, bx) = static_cast<float>(sum_wd / sum_w);
      // Neighbouring estimates share most of their evidence: no credit for averaging.
      variance_out->at<float>(by, bx) = best_v;
    }
}

void RoundFeatureGeometry(std::vector<Feature>* features) {
  for (Feature& f : *features) {
    f.px = {std::round(f.px.x() * 64.f) / 64.f, std::round(f.px.y() * 64.f) / 64.f};
    for (int k = 0; k < 3; ++k) f.point_in_kf[k] = RoundMantissa(f.point_in_kf[k], 16);
    f.size = RoundMantissa(f.size, 11);
    f.angle = RoundMantissa(f.angle, 11);
    f.response = RoundMantissa(f.response, 11);
  }
}

Result<CompressedFeatures> CompressFeatures(const std::vector<Feature>& features,
                                            const std::string& descriptor_bytes) {
  const size_t n = features.size();
  if (n > 0 && descriptor_bytes.size() % n != 0)
    return Status::Error("descriptor bytes are not a whole number per feature");
  std::vector<float> columns;
  columns.reserve(n * 9);
  auto column = [&](auto get) {
    for (const Feature& f : features) columns.push_back(get(f));
  };
  column([](const Feature& f) { return f.px.x(); });
  column([](const Feature& f) { return f.px.y(); });
  column([](const Feature& f) { return f.point_in_kf.x(); });
  column([](const Feature& f) { return f.point_in_kf.y(); });
  column([](const Feature& f) { return f.point_in_kf.z(); });
  column([](const Feature& f) { return f.size; });
  column([](const Feature& f) { return f.angle; });
  column([](const Feature& f) { return f.response; });
  for (const Feature& f : features) {  // int32 bits in a float slot, shuffled alike
    float bits;
    const int32_t octave = f.octave;
    std::memcpy(&bits, &octave, 4);
    columns.push_back(bits);
  }
  const size_t per = n > 0 ? descriptor_bytes.size() / n : 0;
  std::string transposed(descriptor_bytes.size(), '\0');
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < per; ++c) transposed[c * n + i] = descriptor_bytes[i * per + c];
  auto geometry = Deflate(ShuffleFloats(columns));
  auto descriptors = Deflate(transposed);
  if (!geometry.ok() || !descriptors.ok()) return Status::Error("feature compression failed");
  CompressedFeatures out;
  out.count = static_cast<uint32_t>(n);
  out.geometry = std::move(geometry).value();
  out.descriptors = std::move(descriptors).value();
  return out;
}

Status DecompressFeatures(const CompressedFeatures& in, size_t max_count, int bytes_per_descriptor,
                          std::vector<Feature>* features, std::string* descriptor_bytes) {
  const size_t n = in.count;
  if (n > max_count) return Status::Error("too many features");
  if (bytes_per_descriptor < 0) return Status::Error("bad descriptor size");
  auto geometry = Inflate(in.geometry, n * 9 * 4, "feature geometry");
  if (!geometry.ok()) return geometry.status();
  std::vector<float> columns;
  DSLAM_RETURN_IF_ERROR(UnshuffleFloats(*geometry, n * 9, &columns, "feature geometry"));
  for (size_t i = 0; i < n * 8; ++i)
    if (!std::isfinite(columns[i])) return Status::Error("feature with a non-finite value");
  features->assign(n, Feature());
  for (size_t i = 0; i < n; ++i) {
    Feature& f = (*features)[i];
    f.px = {columns[i], columns[n + i]};
    f.point_in_kf = {columns[2 * n + i], columns[3 * n + i], columns[4 * n + i]};
    f.size = columns[5 * n + i];
    f.angle = columns[6 * n + i];
    f.response = columns[7 * n + i];
    int32_t octave;
    std::memcpy(&octave, &columns[8 * n + i], 4);
    f.octave = octave;
  }
  const size_t per = static_cast<size_t>(bytes_per_descriptor);
  auto transposed = Inflate(in.descriptors, n * per, "descriptors");
  if (!transposed.ok()) return transposed.status();
  if (transposed->size() != n * per) return Status::Error("descriptors: wrong size");
  descriptor_bytes->assign(n * per, '\0');
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < per; ++c) (*descriptor_bytes)[i * per + c] = (*transposed)[c * n + i];
  return Status::Ok();
}

CompressedFeatureSigma CompressFeatureSigma(const std::vector<Feature>& features) {
  CompressedFeatureSigma out;
  auto relative = [](const Feature& f) {
    const float z = f.point_in_kf.z();
    return f.depth_sigma > 0.f && z > 0.f && std::isfinite(f.depth_sigma / z) ? f.depth_sigma / z : 0.f;
  };
  float lo = std::numeric_limits<float>::max(), hi = 0.f;
  for (const Feature& f : features) {
    const float r = relative(f);
    if (r <= 0.f) continue;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  if (hi <= 0.f) return out;
  out.min = lo;
  out.max = hi;
  const double span = std::log(static_cast<double>(hi) / lo);
  out.codes.assign(features.size(), '\0');
  for (size_t i = 0; i < features.size(); ++i) {
    const float r = relative(features[i]);
    if (r <= 0.f) continue;
    const double t = span > 0 ? std::log(static_cast<double>(r) / lo) / span : 0.0;
    out.codes[i] = static_cast<char>(1 + std::lround(254.0 * std::clamp(t, 0.0, 1.0)));
  }
  return out;
}

Status DecompressFeatureSigma(const CompressedFeatureSigma& in, std::vector<Feature>* features) {
  if (in.codes.empty()) return Status::Ok();
  if (in.codes.size() != features->size())
    return Status::Error("feature depth sigma: " + std::to_string(in.codes.size()) + " codes for " +
                         std::to_string(features->size()) + " features");
  if (!(std::isfinite(in.min) && std::isfinite(in.max) && in.min > 0.f && in.max >= in.min))
    return Status::Error("feature depth sigma: range is not finite and positive");
  const double span = std::log(static_cast<double>(in.max) / in.min);
  for (size_t i = 0; i < features->size(); ++i) {
    const auto code = static_cast<uint8_t>(in.codes[i]);
    Feature& f = (*features)[i];
    f.depth_sigma = 0.f;
    if (code == 0 || !(f.point_in_kf.z() > 0.f)) continue;
    const double r = in.min * std::exp(span * (code - 1) / 254.0);
    f.depth_sigma = static_cast<float>(r * f.point_in_kf.z());
  }
  return Status::Ok();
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
  if (options.variance_block < 1 || options.variance_block > 64)
    return Status::Error("depth codec variance_block must be in 1..64");
  if (options.depth_downscale < 1 || options.depth_downscale > 8)
    return Status::Error("depth codec depth_downscale must be in 1..8");
  if (options.depth_downscale > 1 && !options.lossless_depth) {
    for (int y = 0; y < inv_depth.rows; ++y)
      for (int x = 0; x < inv_depth.cols; ++x) {
        const float d = inv_depth.at<float>(y, x), v = variance.at<float>(y, x);
        if (d > 0.f && (!std::isfinite(d) || !std::isfinite(v) || v < 0.f))
          return Status::Error("non-finite or negative depth/variance at a semi-dense pixel");
      }
    cv::Mat d_small, v_small;
    DownscaleDepth(inv_depth, variance, options.depth_downscale, &d_small, &v_small);
    DepthCodecOptions full = options;
    full.depth_downscale = 1;
    auto out = CompressDepth(d_small, v_small, full);
    if (out.ok()) out->downscale = static_cast<uint32_t>(options.depth_downscale);
    return out;
  }
  const int w = inv_depth.cols, h = inv_depth.rows;
  std::string mask((static_cast<size_t>(w) * h + 7) / 8, '\0');
  std::vector<float> depths, variances;
  float d_min = std::numeric_limits<float>::max(), d_max = 0.f;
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
    }
  }
  CompressedDepth out;
  out.encoding =
      options.lossless_depth ? DepthEncoding::kRawZlib : DepthEncoding::kRelativeSigmaBlock;
  out.valid_count = static_cast<uint32_t>(depths.size());
  if (depths.empty()) return out;
  auto mask_z = Deflate(mask);
  if (!mask_z.ok()) return Status::Error("depth compression failed");
  out.mask = std::move(mask_z).value();
  if (options.lossless_depth) {
    auto d_z = Deflate(ShuffleFloats(depths));
    auto v_z = Deflate(ShuffleFloats(variances));
    if (!d_z.ok() || !v_z.ok()) return Status::Error("depth compression failed");
    out.inv_depth = std::move(d_z).value();
    out.variance = std::move(v_z).value();
    return out;
  }
  out.inv_depth_bits = options.inv_depth_bits;
  out.variance_bits = options.variance_bits;
  out.variance_block = options.variance_block;
  out.inv_depth_min = d_min;
  out.inv_depth_max = d_max;

  // Largest relative sigma per block; 0 where every pixel of the block has V == 0.
  const int b = options.variance_block;
  const int bw = (w + b - 1) / b, bh = (h + b - 1) / b;
  std::vector<float> block_r(static_cast<size_t>(bw) * bh, -1.f);
  std::vector<int32_t> d_codes(static_cast<size_t>(w) * h, -1);
  const uint32_t d_steps = (1u << options.inv_depth_bits) - 1;
  const double d_log_min = std::log(double{d_min}), d_range = std::log(double{d_max}) - d_log_min;
  size_t k = 0;
  for (size_t i = 0; i < d_codes.size(); ++i) {
    if (!MaskBit(mask, i)) continue;
    d_codes[i] = static_cast<int32_t>(LogCode(depths[k], d_log_min, d_range, d_steps));
    const size_t blk = (i / w / b) * bw + (i % w) / b;
    const float r = std::sqrt(variances[k]) / depths[k];
    block_r[blk] = std::max(block_r[blk], std::isfinite(r) ? r : 0.f);
    ++k;
  }
  float r_min = std::numeric_limits<float>::max(), r_max = 0.f;
  for (float r : block_r)
    if (r > 0.f) r_min = std::min(r_min, r), r_max = std::max(r_max, r);
  if (r_max == 0.f) r_min = r_max = 1.f;  // every variance is an exact zero
  out.variance_min = r_min;
  out.variance_max = r_max;
  const uint32_t v_steps = (1u << options.variance_bits) - 2;  // code 0 = exact zero
  const double r_log_min = std::log(double{r_min}), r_range = std::log(double{r_max}) - r_log_min;
  std::vector<int32_t> v_codes(block_r.size(), -1);
  for (size_t i = 0; i < block_r.size(); ++i) {
    if (block_r[i] < 0.f) continue;
    // Rounded up: the decoded sigma bounds the block's largest from above.
    const double t = r_range > 0 ? (std::log(double{block_r[i]}) - r_log_min) / r_range : 0.0;
    v_codes[i] = block_r[i] > 0.f ? static_cast<int32_t>(
                                        1 + std::ceil(std::clamp(t, 0.0, 1.0) * v_steps - 1e-9))
                                  : 0;
  }
  auto d_z = Deflate(ResidualCode(d_codes, w, h));
  auto v_z = Deflate(ResidualCode(v_codes, bw, bh));
  if (!d_z.ok() || !v_z.ok()) return Status::Error("depth compression failed");
  out.inv_depth = std::move(d_z).value();
  out.variance = std::move(v_z).value();
  return out;
}

Status DecompressDepth(const CompressedDepth& in, int width, int height, cv::Mat* inv_depth,
                       cv::Mat* variance) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide)
    return Status::Error("depth size outside 1.." + std::to_string(kMaxImageSide));
  if (in.downscale > 8) return Status::Error("depth downscale outside 0..8");
  if (in.downscale > 1) {
    const int f = static_cast<int>(in.downscale);
    const int w = (width + f - 1) / f, h = (height + f - 1) / f;
    CompressedDepth small = in;
    small.downscale = 1;
    cv::Mat d_small, v_small;
    DSLAM_RETURN_IF_ERROR(DecompressDepth(small, w, h, &d_small, &v_small));
    *inv_depth = cv::Mat::zeros(height, width, CV_32FC1);
    *variance = cv::Mat::zeros(height, width, CV_32FC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        inv_depth->at<float>(y * f, x * f) = d_small.at<float>(y, x);
        variance->at<float>(y * f, x * f) = v_small.at<float>(y, x);
      }
    return Status::Ok();
  }
  *inv_depth = cv::Mat::zeros(height, width, CV_32FC1);
  *variance = cv::Mat::zeros(height, width, CV_32FC1);
  const size_t pixels = static_cast<size_t>(width) * height;
  if (in.valid_count == 0) return Status::Ok();
  if (in.valid_count > pixels) return Status::Error("depth valid_count larger than the image");
  auto mask = Inflate(in.mask, (pixels + 7) / 8, "depth mask");
  if (!mask.ok()) return mask.status();
  if (mask->size() != (pixels + 7) / 8) return Status::Error("depth mask has the wrong size");
  std::vector<int32_t> d_codes(pixels, -1);
  size_t k = 0;
  for (size_t i = 0; i < pixels; ++i) {
    if (!MaskBit(*mask, i)) continue;
    d_codes[i] = 0;
    ++k;
  }
  if (k != in.valid_count) return Status::Error("depth mask does not have valid_count pixels");

  if (in.encoding == DepthEncoding::kRawZlib) {
    const size_t bytes = static_cast<size_t>(in.valid_count) * 4;
    auto d_raw = Inflate(in.inv_depth, bytes, "inv_depth values");
    if (!d_raw.ok()) return d_raw.status();
    auto v_raw = Inflate(in.variance, bytes, "variance values");
    if (!v_raw.ok()) return v_raw.status();
    std::vector<float> d, v;
    DSLAM_RETURN_IF_ERROR(UnshuffleFloats(*d_raw, in.valid_count, &d, "inv_depth"));
    DSLAM_RETURN_IF_ERROR(UnshuffleFloats(*v_raw, in.valid_count, &v, "variance"));
    k = 0;
    for (size_t i = 0; i < pixels; ++i) {
      if (d_codes[i] < 0) continue;
      if (!(d[k] > 0.f) || !std::isfinite(d[k]) || !std::isfinite(v[k]) || v[k] < 0.f)
        return Status::Error("depth: non-finite or non-positive value");
      inv_depth->at<float>(static_cast<int>(i / width), static_cast<int>(i % width)) = d[k];
      variance->at<float>(static_cast<int>(i / width), static_cast<int>(i % width)) = v[k];
      ++k;
    }
    return Status::Ok();
  }
  if (in.encoding != DepthEncoding::kLogDeltaZlib &&
      in.encoding != DepthEncoding::kRelativeSigmaBlock)
    return Status::Error("unknown depth encoding " +
                         std::to_string(static_cast<uint32_t>(in.encoding)));
  const bool blocks = in.encoding == DepthEncoding::kRelativeSigmaBlock;
  if (in.inv_depth_bits < 1 || in.inv_depth_bits > 16 || in.variance_bits < 2 ||
      in.variance_bits > 16) {
    return Status::Error("depth code bits outside 1..16");
  }
  if (blocks && (in.variance_block < 1 || in.variance_block > 64))
    return Status::Error("depth variance block outside 1..64");
  if (!FiniteRange(in.inv_depth_min, in.inv_depth_max) ||
      !FiniteRange(in.variance_min, in.variance_max)) {
    return Status::Error("depth value range is not finite, positive and ordered");
  }
  const int b = blocks ? static_cast<int>(in.variance_block) : 1;
  const int bw = (width + b - 1) / b, bh = (height + b - 1) / b;
  std::vector<int32_t> v_codes(static_cast<size_t>(bw) * bh, -1);
  size_t v_count = 0;
  for (size_t i = 0; i < pixels; ++i) {
    if (d_codes[i] < 0) continue;
    int32_t& c = v_codes[(i / width / b) * bw + (i % width) / b];
    if (c < 0) ++v_count;
    c = 0;
  }
  const size_t max_code_bytes = static_cast<size_t>(in.valid_count) * 3;
  auto d_raw = Inflate(in.inv_depth, max_code_bytes, "inv_depth codes");
  if (!d_raw.ok()) return d_raw.status();
  auto v_raw = Inflate(in.variance, v_count * 3, "variance codes");
  if (!v_raw.ok()) return v_raw.status();
  const uint32_t d_steps = (1u << in.inv_depth_bits) - 1;
  const uint32_t v_steps = (1u << in.variance_bits) - 2;
  DSLAM_RETURN_IF_ERROR(ResidualDecode(*d_raw, width, height, d_steps, &d_codes, "inv_depth"));
  DSLAM_RETURN_IF_ERROR(ResidualDecode(*v_raw, bw, bh, v_steps + 1, &v_codes, "variance"));

  const double d_log_min = std::log(double{in.inv_depth_min});
  const double d_range = std::log(double{in.inv_depth_max}) - d_log_min;
  const double v_log_min = std::log(double{in.variance_min});
  const double v_range = std::log(double{in.variance_max}) - v_log_min;
  for (size_t i = 0; i < pixels; ++i) {
    if (d_codes[i] < 0) continue;
    const int y = static_cast<int>(i / width), x = static_cast<int>(i % width);
    const double d = LogValue(static_cast<uint32_t>(d_codes[i]), d_log_min, d_range, d_steps);
    inv_depth->at<float>(y, x) = static_cast<float>(d);
    const int32_t vc = v_codes[(i / width / b) * bw + (i % width) / b];
    if (vc == 0) continue;
    const double v = LogValue(static_cast<uint32_t>(vc - 1), v_log_min, v_range, v_steps);
    const float value = static_cast<float>(blocks ? (v * d) * (v * d) : v);
    // A relative sigma times a huge inverse depth can overflow float: refuse, never store inf.
    if (!std::isfinite(value) || !std::isfinite(inv_depth->at<float>(y, x)))
      return Status::Error("depth: a decoded inverse depth or variance is not finite (value range too large)");
    variance->at<float>(y, x) = value;
  }
  return Status::Ok();
}

}  // namespace dslam::common
