// ToProto/FromProto of Keyframe: JPEG/PNG image, compressed semi-dense depth, packed
// features (repeated KeyframeFeature is still read).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "common/map/feature_depth.h"
#include "common/wire/proto_convert.h"

namespace dslam::common {
namespace {

// Bytes of one descriptor row on the wire, and the cv::Mat layout it maps to.
struct DescriptorLayout {
  int bytes = 0;
  int cols = 0;
  int cv_type = 0;
};

DescriptorLayout LayoutOf(DescriptorType type) {
  switch (type) {
    // SIFT components are 0..255 by construction (OpenCV scales and saturates them):
    // one byte each on the wire, floats in memory.
    case DescriptorType::kSift: return {128, 128, CV_32FC1};
    case DescriptorType::kOrb: return {32, 32, CV_8UC1};
    default: return {0, 0, 0};
  }
}

bool AllFinite(std::initializer_list<float> values) {
  for (float v : values)
    if (!std::isfinite(v)) return false;
  return true;
}

// Indices of the `max` strongest features (all when max <= 0), in their original order.
std::vector<size_t> StrongestFeatures(const std::vector<Feature>& features, int max) {
  std::vector<size_t> keep(features.size());
  std::iota(keep.begin(), keep.end(), size_t{0});
  if (max <= 0 || features.size() <= static_cast<size_t>(max)) return keep;
  std::stable_sort(keep.begin(), keep.end(), [&](size_t a, size_t b) {
    return features[a].response > features[b].response;
  });
  keep.resize(static_cast<size_t>(max));
  std::sort(keep.begin(), keep.end());
  return keep;
}


// The depth sigma of `features` (the wire's, geometry rounded) as a receiver of the keyframe
// with its depth would read it: FeatureDepthSigma over the maps this codec would send,
// decoded (0 without depth).
Result<std::vector<float>> SigmaFromWireDepth(const Keyframe& in, const DepthCodecOptions& options,
                                              const std::vector<Feature>& features) {
  std::vector<float> sigma(features.size(), 0.f);
  if (in.inv_depth.empty()) return sigma;
  auto compressed = CompressDepth(in.inv_depth, in.variance, options);
  if (!compressed.ok()) return compressed.status();
  Keyframe decoded;
  decoded.camera = in.camera;
  DSLAM_RETURN_IF_ERROR(DecompressDepth(*compressed, in.inv_depth.cols, in.inv_depth.rows,
                                        &decoded.inv_depth, &decoded.variance));
  decoded.features = features;
  for (Feature& f : decoded.features) f.depth_sigma = 0.f;  // read from the decoded maps
  for (size_t j = 0; j < features.size(); ++j)
    sigma[j] = static_cast<float>(FeatureDepthSigma(decoded, static_cast<int>(j)));
  return sigma;
}

// The descriptor type and features of `in` into `kf` (its id, pose, camera, pixels already
// read), then `kf` into `out`.
Status FeaturesFromProto(const proto::Keyframe& in, Keyframe kf, Keyframe* out) {
  const std::string where = "keyframe " + kf.id.ToString();
  if (!proto::DescriptorType_IsValid(in.descriptor_type()))
    return Status::Error(where + ": unknown descriptor type");
  kf.descriptor_type = static_cast<DescriptorType>(in.descriptor_type());
  const DescriptorLayout layout = LayoutOf(kf.descriptor_type);
  if (in.has_packed_features()) {
    if (in.features_size() > 0)
      return Status::Error(where + ": both packed and repeated features");
    CompressedFeatures c;
    c.count = in.packed_features().count();
    c.geometry = in.packed_features().geometry();
    c.descriptors = in.packed_features().descriptors();
    std::string bytes;
    DSLAM_RETURN_IF_ERROR(
        DecompressFeatures(c, kMaxFeaturesPerKeyframe, layout.bytes, &kf.features, &bytes)
            .WithContext(where));
    CompressedFeatureSigma sigma;
    sigma.codes = in.packed_features().depth_sigma();
    sigma.min = in.packed_features().depth_sigma_min();
    sigma.max = in.packed_features().depth_sigma_max();
    DSLAM_RETURN_IF_ERROR(DecompressFeatureSigma(sigma, &kf.features).WithContext(where));
    const uint32_t bits = in.packed_features().descriptor_bits();
    const float descriptor_max = in.packed_features().descriptor_max();
    const bool sqrt_codes = bits != 0 && bits != 8;
    if (sqrt_codes && !(bits >= 2 && bits < 8 && layout.cv_type == CV_32FC1))
      return Status::Error(where + ": descriptor_bits " + std::to_string(bits) + " not valid here");
    const float levels = sqrt_codes ? static_cast<float>((1u << bits) - 1) : 0.f;
    if (sqrt_codes && !(std::isfinite(descriptor_max) && descriptor_max > 0.f && descriptor_max <= 255.f))
      return Status::Error(where + ": descriptor_max outside (0, 255]");
    if (layout.bytes > 0) {
      const int n = static_cast<int>(kf.features.size());
      kf.descriptors.create(n, layout.cols, layout.cv_type);
      for (int i = 0; i < n; ++i) {
        const auto* row = reinterpret_cast<const uint8_t*>(&bytes[static_cast<size_t>(i) * layout.bytes]);
        if (sqrt_codes) {
          float* v = kf.descriptors.ptr<float>(i);
          for (int k = 0; k < layout.cols; ++k) {
            if (row[k] > levels) return Status::Error(where + ": descriptor code above 2^bits - 1");
            const float t = row[k] / levels;
            v[k] = descriptor_max * t * t;
          }
        } else if (layout.cv_type == CV_32FC1) {
          float* v = kf.descriptors.ptr<float>(i);
          for (int k = 0; k < layout.cols; ++k) v[k] = row[k];
        } else {
          std::memcpy(kf.descriptors.ptr<char>(i), row, layout.bytes);
        }
      }
    }
    *out = std::move(kf);
    return Status::Ok();
  }
  const size_t n = static_cast<size_t>(in.features_size());
  if (n > kMaxFeaturesPerKeyframe) return Status::Error(where + ": too many features");
  kf.features.resize(n);
  if (layout.bytes > 0) kf.descriptors.create(static_cast<int>(n), layout.cols, layout.cv_type);
  for (size_t i = 0; i < n; ++i) {
    const proto::KeyframeFeature& p = in.features(static_cast<int>(i));
    if (!AllFinite({p.px_x(), p.px_y(), p.point_x(), p.point_y(), p.point_z(), p.size(),
                    p.angle(), p.response()})) {
      return Status::Error(where + ": feature " + std::to_string(i) + " has a non-finite value");
    }
    if (p.descriptor_bytes().size() != static_cast<size_t>(layout.bytes)) {
      return Status::Error(where + ": feature " + std::to_string(i) + " descriptor has " +
                           std::to_string(p.descriptor_bytes().size()) + " bytes, expected " +
                           std::to_string(layout.bytes));
    }
    Feature& f = kf.features[i];
    f.px = {p.px_x(), p.px_y()};
    f.point_in_kf = {p.point_x(), p.point_y(), p.point_z()};
    f.size = p.size();
    f.angle = p.angle();
    f.response = p.response();
    f.octave = p.octave();
    if (layout.bytes > 0) {
      const auto* bytes = reinterpret_cast<const uint8_t*>(p.descriptor_bytes().data());
      if (layout.cv_type == CV_32FC1) {
        float* v = kf.descriptors.ptr<float>(static_cast<int>(i));
        for (int k = 0; k < layout.cols; ++k) v[k] = bytes[k];
      } else {
        std::memcpy(kf.descriptors.ptr<char>(static_cast<int>(i)), bytes, layout.bytes);
      }
    }
  }
  *out = std::move(kf);
  return Status::Ok();
}

}  // namespace

Status ToProto(const Keyframe& in, const DepthCodecOptions& options, proto::Keyframe* out) {
  out->set_id(in.id.Packed());
  out->set_timestamp_s(in.timestamp_s);
  ToProto(in.map_from_kf, out->mutable_map_from_kf());
  ToProto(in.camera, out->mutable_camera());
  if (options.image_downscale < 1 || options.image_downscale > 2)
    return Status::Error("image_downscale must be 1 or 2");
  const bool with_image = !options.features_only && !in.image.empty();
  cv::Mat image = in.image;
  if (options.image_downscale == 2 && with_image) {
    cv::resize(in.image, image, cv::Size((in.image.cols + 1) / 2, (in.image.rows + 1) / 2), 0, 0,
               cv::INTER_AREA);
    out->set_image_downscale(2);
  }
  if (with_image && options.jpeg_quality > 0) {
    auto jpeg = EncodeJpeg(image, options.jpeg_quality);
    if (!jpeg.ok()) return jpeg.status().WithContext("keyframe " + in.id.ToString());
    out->set_image_jpeg(std::move(jpeg).value());
  } else if (with_image) {
    auto png = EncodePng(image, options.png_compression);
    if (!png.ok()) return png.status().WithContext("keyframe " + in.id.ToString());
    out->set_image_png(std::move(png).value());
  }

  if (!in.inv_depth.empty() && !options.features_only) {
    if (in.inv_depth.size() != in.image.size())
      return Status::Error("keyframe " + in.id.ToString() + ": depth size differs from image");
    auto depth = CompressDepth(in.inv_depth, in.variance, options);
    if (!depth.ok()) return depth.status().WithContext("keyframe " + in.id.ToString());
    proto::SemiDenseDepth* d = out->mutable_depth();
    d->set_encoding(static_cast<proto::SemiDenseDepth::Encoding>(depth->encoding));
    d->set_valid_count(depth->valid_count);
    d->set_mask(std::move(depth->mask));
    d->set_inv_depth_min(depth->inv_depth_min);
    d->set_inv_depth_max(depth->inv_depth_max);
    d->set_inv_depth_bits(depth->inv_depth_bits);
    d->set_inv_depth(std::move(depth->inv_depth));
    d->set_variance_min(depth->variance_min);
    d->set_variance_max(depth->variance_max);
    d->set_variance_bits(depth->variance_bits);
    d->set_variance_block(depth->variance_block);
    d->set_variance(std::move(depth->variance));
    if (depth->downscale > 1) d->set_downscale(depth->downscale);
  }

  const DescriptorType type = options.without_descriptors ? DescriptorType::kNone : in.descriptor_type;
  const DescriptorLayout layout = LayoutOf(type);
  out->set_descriptor_type(static_cast<proto::DescriptorType>(type));
  if (layout.bytes > 0 &&
      (in.descriptors.rows != static_cast<int>(in.features.size()) ||
       in.descriptors.cols != layout.cols || in.descriptors.type() != layout.cv_type)) {
    return Status::Error("keyframe " + in.id.ToString() +
                         ": descriptors do not match features/descriptor type");
  }
  if (options.descriptor_bits < 2 || options.descriptor_bits > 8)
    return Status::Error("descriptor_bits must be in 2..8");
  const std::vector<size_t> keep = StrongestFeatures(in.features, options.max_features);
  std::vector<Feature> features;
  features.reserve(keep.size());
  for (size_t i : keep) features.push_back(in.features[i]);
  if (options.round_feature_geometry) RoundFeatureGeometry(&features);
  if (options.features_only) {
    auto sigma = SigmaFromWireDepth(in, options, features);
    if (!sigma.ok()) return sigma.status().WithContext("keyframe " + in.id.ToString());
    for (size_t j = 0; j < keep.size(); ++j)
      if (features[j].depth_sigma <= 0.f) features[j].depth_sigma = (*sigma)[j];
  }
  // SIFT on fewer bits: q = round(L sqrt(v / max)), L = 2^bits - 1, over the keyframe's
  // largest component.
  const bool sqrt_codes = layout.cv_type == CV_32FC1 && options.descriptor_bits < 8;
  const float levels = static_cast<float>((1 << options.descriptor_bits) - 1);
  float descriptor_max = 0.f;
  if (layout.cv_type == CV_32FC1) {
    for (size_t i : keep) {
      const cv::Mat row = in.descriptors.row(static_cast<int>(i));
      if (!cv::checkRange(row, true))
        return Status::Error("keyframe " + in.id.ToString() + ": descriptor not finite");
      double lo = 0, hi = 0;
      cv::minMaxLoc(row, &lo, &hi);
      descriptor_max = std::max(descriptor_max, std::min(255.f, static_cast<float>(hi)));
    }
    descriptor_max = std::max(descriptor_max, 1.f);
  }
  std::string bytes(keep.size() * static_cast<size_t>(layout.bytes), '\0');
  for (size_t j = 0; j < keep.size() && layout.bytes > 0; ++j) {
    const cv::Mat row = in.descriptors.row(static_cast<int>(keep[j]));
    char* dst = &bytes[j * layout.bytes];
    if (sqrt_codes) {
      const float* v = row.ptr<float>();
      for (int k = 0; k < layout.cols; ++k) {
        const float t = std::clamp(v[k] / descriptor_max, 0.f, 1.f);
        dst[k] = static_cast<char>(std::lround(levels * std::sqrt(t)));
      }
    } else if (layout.cv_type == CV_32FC1) {
      const float* v = row.ptr<float>();
      for (int k = 0; k < layout.cols; ++k) dst[k] = static_cast<char>(cv::saturate_cast<uchar>(v[k]));
    } else {
      std::memcpy(dst, row.ptr<char>(), layout.bytes);
    }
  }
  auto packed = CompressFeatures(features, bytes);
  if (!packed.ok()) return packed.status().WithContext("keyframe " + in.id.ToString());
  proto::PackedFeatures* p = out->mutable_packed_features();
  if (sqrt_codes) {
    p->set_descriptor_bits(static_cast<uint32_t>(options.descriptor_bits));
    p->set_descriptor_max(descriptor_max);
  }
  p->set_count(packed->count);
  p->set_geometry(std::move(packed->geometry));
  p->set_descriptors(std::move(packed->descriptors));
  CompressedFeatureSigma sigma = CompressFeatureSigma(features);
  if (!sigma.codes.empty()) {
    p->set_depth_sigma(std::move(sigma.codes));
    p->set_depth_sigma_min(sigma.min);
    p->set_depth_sigma_max(sigma.max);
  }
  return Status::Ok();
}

Status FromProto(const proto::Keyframe& in, Keyframe* out) {
  Keyframe kf;
  DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(in.id(), &kf.id));
  const std::string where = "keyframe " + kf.id.ToString();
  if (!std::isfinite(in.timestamp_s())) return Status::Error(where + ": timestamp not finite");
  kf.timestamp_s = in.timestamp_s();
  DSLAM_RETURN_IF_ERROR(FromProto(in.map_from_kf(), &kf.map_from_kf).WithContext(where));
  DSLAM_RETURN_IF_ERROR(FromProto(in.camera(), &kf.camera).WithContext(where));
  if (!in.image_png().empty() && !in.image_jpeg().empty())
    return Status::Error(where + ": both a PNG and a JPEG image");
  if (in.image_png().empty() && in.image_jpeg().empty()) {
    // Features only (the mnode's form): no pixels at all.
    if (in.has_depth()) return Status::Error(where + ": depth without an image");
    return FeaturesFromProto(in, std::move(kf), out);
  }
  auto image = in.image_jpeg().empty() ? DecodePng(in.image_png()) : DecodeJpeg(in.image_jpeg());
  if (!image.ok()) return image.status().WithContext(where);
  kf.image = std::move(image).value();
  if (in.image_downscale() > 2) return Status::Error(where + ": image_downscale must be 0, 1 or 2");
  const int scale = std::max(1, static_cast<int>(in.image_downscale()));
  if (kf.image.cols != (kf.camera.width + scale - 1) / scale ||
      kf.image.rows != (kf.camera.height + scale - 1) / scale)
    return Status::Error(where + ": image size differs from the camera size / image_downscale");
  if (scale > 1) {
    cv::Mat full;
    cv::resize(kf.image, full, cv::Size(kf.camera.width, kf.camera.height), 0, 0, cv::INTER_LINEAR);
    kf.image = full;
  }

  if (in.has_depth()) {
    const proto::SemiDenseDepth& d = in.depth();
    CompressedDepth c;
    c.encoding = static_cast<DepthEncoding>(d.encoding());
    c.valid_count = d.valid_count();
    c.mask = d.mask();
    c.inv_depth_min = d.inv_depth_min();
    c.inv_depth_max = d.inv_depth_max();
    c.inv_depth_bits = d.inv_depth_bits();
    c.inv_depth = d.inv_depth();
    c.variance_min = d.variance_min();
    c.variance_max = d.variance_max();
    c.variance_bits = d.variance_bits();
    c.variance_block = d.variance_block();
    c.variance = d.variance();
    c.downscale = d.downscale();
    DSLAM_RETURN_IF_ERROR(DecompressDepth(c, kf.image.cols, kf.image.rows, &kf.inv_depth,
                                          &kf.variance)
                              .WithContext(where));
  }

  return FeaturesFromProto(in, std::move(kf), out);
}

}  // namespace dslam::common
