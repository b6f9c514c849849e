#include "render/texture.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dslam::tools {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// Fractal sum of lattice noise octaves from coarse_m down to fine_m (halving each octave,
// never finer than 1.5 texels); persistence close to 1 keeps the fine scales strong.
cv::Mat Fbm(int width, int height, double texel_m, double coarse_m, double fine_m,
            double persistence, std::mt19937* rng) {
  cv::Mat sum = cv::Mat::zeros(height, width, CV_32F);
  double norm = 0.0, amplitude = 1.0;
  for (double scale = coarse_m; scale >= fine_m * 0.999; scale *= 0.5) {
    const double cell_px = scale / texel_m;
    if (cell_px < 1.5) break;
    sum += amplitude * LatticeNoise(width, height, cell_px, cell_px, rng);
    norm += amplitude;
    amplitude *= persistence;
  }
  return norm > 0.0 ? sum * (1.6 / norm) : sum;
}

void WoodTexels(double texel_m, const ProceduralTextureParams& p, std::mt19937* rng,
                cv::Mat* texels) {
  const int w = texels->cols, h = texels->rows;
  const double along_cell = 0.02 / texel_m, across_cell = std::max(1.5, 0.0012 / texel_m);
  // Fibres: long along the grain, thin across it. Ring wobble: slow, also along the grain.
  const cv::Mat fibre = p.grain_along_u ? LatticeNoise(w, h, along_cell, across_cell, rng)
                                        : LatticeNoise(w, h, across_cell, along_cell, rng);
  const double wob_along = 0.09 / texel_m, wob_across = 0.03 / texel_m;
  const cv::Mat warp = p.grain_along_u ? LatticeNoise(w, h, wob_along, wob_across, rng)
                                       : LatticeNoise(w, h, wob_across, wob_along, rng);
  const cv::Mat noise = Fbm(w, h, texel_m, 0.16, 0.0025, 0.8, rng);
  const double ring_offset = std::uniform_real_distribution<double>(0.0, 1.0)(*rng);
  for (int r = 0; r < h; ++r) {
    float* out = texels->ptr<float>(r);
    const float* f = fibre.ptr<float>(r);
    const float* wp = warp.ptr<float>(r);
    const float* n = noise.ptr<float>(r);
    for (int c = 0; c < w; ++c) {
      const double across = (p.grain_along_u ? r : c) * texel_m;
      const double phase = across / p.ring_spacing_m + 2.5 * wp[c] + ring_offset;
      double ring = 0.5 + 0.5 * std::sin(kTwoPi * phase);
      ring *= ring;
      ring *= ring;
      const double v = p.base * (1.0 - 0.35 * ring) + 0.06 * f[c] + 0.34 * n[c];
      out[c] = static_cast<float>(std::clamp(v, 0.02, 0.98));
    }
  }
}

void ConcreteTexels(double texel_m, const ProceduralTextureParams& p, std::mt19937* rng,
                    cv::Mat* texels) {
  const int w = texels->cols, h = texels->rows;
  const cv::Mat noise = Fbm(w, h, texel_m, 0.32, 0.008, 0.8, rng);
  const double speck_cell = std::max(1.5, 0.012 / texel_m);
  const cv::Mat speck = LatticeNoise(w, h, speck_cell, speck_cell, rng);
  for (int r = 0; r < h; ++r) {
    float* out = texels->ptr<float>(r);
    const float* n = noise.ptr<float>(r);
    const float* s = speck.ptr<float>(r);
    for (int c = 0; c < w; ++c) {
      const double v = p.base + 0.35 * n[c] - (s[c] > 0.3f ? 0.25 : 0.0);
      out[c] = static_cast<float>(std::clamp(v, 0.02, 0.98));
    }
  }
}

}  // namespace

cv::Mat LatticeNoise(int width, int height, double cell_u_px, double cell_v_px,
                     std::mt19937* rng) {
  const int nu = static_cast<int>(std::ceil(width / cell_u_px)) + 4;
  const int nv = static_cast<int>(std::ceil(height / cell_v_px)) + 4;
  cv::Mat lattice(nv, nu, CV_32F);
  std::uniform_real_distribution<float> unit(-0.5f, 0.5f);
  for (int r = 0; r < nv; ++r) {
    float* row = lattice.ptr<float>(r);
    for (int c = 0; c < nu; ++c) row[c] = unit(*rng);
  }
  const int up_w = std::max(width + 1, static_cast<int>(std::lround(nu * cell_u_px)));
  const int up_h = std::max(height + 1, static_cast<int>(std::lround(nv * cell_v_px)));
  cv::Mat up;
  cv::resize(lattice, up, cv::Size(up_w, up_h), 0, 0, cv::INTER_CUBIC);
  // Skip the first cell: the border of a bicubic upsampling is not noise-like.
  const int off_u = std::min(up_w - width, static_cast<int>(cell_u_px));
  const int off_v = std::min(up_h - height, static_cast<int>(cell_v_px));
  return up(cv::Rect(off_u, off_v, width, height)).clone();
}

ProceduralTextureParams ProceduralTextureParams::Random(TextureStyle style, std::mt19937* rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ProceduralTextureParams p;
  p.style = style;
  p.noise_seed = (*rng)();
  p.base = style == TextureStyle::kWood ? 0.35 + 0.35 * unit(*rng) : 0.45 + 0.15 * unit(*rng);
  p.grain_along_u = unit(*rng) < 0.7;
  p.ring_spacing_m = 0.003 + 0.006 * unit(*rng);
  return p;
}

namespace {

// Knots, stains and specks: blobs of random size, shape and contrast scattered over the
// surface. Grain and noise alone repeat too much for descriptors to tell places apart; the
// blobs make every patch of the scene distinctive for a feature detector.
void AddMarkings(double texel_m, std::mt19937* rng, cv::Mat* texels) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double area_m2 = texels->cols * texels->rows * texel_m * texel_m;
  const int count = static_cast<int>(area_m2 / (0.045 * 0.045));
  for (int i = 0; i < count; ++i) {
    const cv::Point2d centre(unit(*rng) * texels->cols, unit(*rng) * texels->rows);
    const double radius_m = 0.002 + 0.014 * unit(*rng) * unit(*rng);
    const double aspect = 0.35 + 0.65 * unit(*rng);
    const cv::Size2d axes(radius_m / texel_m, aspect * radius_m / texel_m);
    const double value = unit(*rng) < 0.6 ? 0.05 + 0.2 * unit(*rng) : 0.75 + 0.25 * unit(*rng);
    const double angle = 180.0 * unit(*rng);
    const int shift = 4;
    cv::ellipse(*texels,
                cv::Point(cvRound(centre.x * (1 << shift)), cvRound(centre.y * (1 << shift))),
                cv::Size(cvRound(axes.width * (1 << shift)), cvRound(axes.height * (1 << shift))),
                angle, 0, 360, cv::Scalar(value), cv::FILLED, cv::LINE_AA, shift);
  }
}

}  // namespace

Texture MakeProceduralTexture(int width, int height, double texel_m,
                              const ProceduralTextureParams& params) {
  Texture texture;
  texture.texels.create(std::max(height, 2), std::max(width, 2), CV_32F);
  std::mt19937 rng(params.noise_seed);
  if (params.style == TextureStyle::kWood) {
    WoodTexels(texel_m, params, &rng, &texture.texels);
  } else {
    ConcreteTexels(texel_m, params, &rng, &texture.texels);
  }
  AddMarkings(texel_m, &rng, &texture.texels);
  return texture;
}

common::Result<std::vector<Texture>> LoadTextureDir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return common::Status::Error("texture folder not found: " + dir);
  }
  std::vector<std::string> paths;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp") {
      paths.push_back(entry.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  std::vector<Texture> textures;
  for (const auto& path : paths) {
    const cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (grey.empty() || grey.cols < 2 || grey.rows < 2) {
      return common::Status::Error("cannot read texture image " + path);
    }
    Texture t;
    grey.convertTo(t.texels, CV_32F, 1.0 / 255.0);
    textures.push_back(std::move(t));
  }
  if (textures.empty()) return common::Status::Error("no images in texture folder " + dir);
  return textures;
}

Texture FitPhoto(const Texture& photo, int width, int height) {
  Texture t;
  cv::resize(photo.texels, t.texels, cv::Size(std::max(width, 2), std::max(height, 2)), 0, 0,
             cv::INTER_AREA);
  return t;
}

}  // namespace dslam::tools
