// Grey-level textures for the synthetic scene, precomputed once per surface: procedural
// wood grain plus multi-scale value noise (strong texture at every scale, good for both
// feature detectors and direct methods), or photographs from a folder.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/core/status.h"

namespace dslam::tools {

// A single-channel float texture (values roughly in [0, 1]) with bilinear lookup.
struct Texture {
  cv::Mat texels;  // CV_32F

  int width() const { return texels.cols; }
  int height() const { return texels.rows; }
  // Bilinear lookup at texel coordinates (0,0 = centre of the first texel), clamped.
  float Sample(float u, float v) const {
    const float max_u = static_cast<float>(texels.cols) - 1.001f;
    const float max_v = static_cast<float>(texels.rows) - 1.001f;
    u = u < 0.f ? 0.f : (u > max_u ? max_u : u);
    v = v < 0.f ? 0.f : (v > max_v ? max_v : v);
    const int iu = static_cast<int>(u);
    const int iv = static_cast<int>(v);
    const float fu = u - static_cast<float>(iu);
    const float fv = v - static_cast<float>(iv);
    const float* row0 = texels.ptr<float>(iv) + iu;
    const float* row1 = texels.ptr<float>(iv + 1) + iu;
    const float top = row0[0] + fu * (row0[1] - row0[0]);
    const float bottom = row1[0] + fu * (row1[1] - row1[0]);
    return top + fv * (bottom - top);
  }
};

enum class TextureStyle {
  kWood,      // wood grain rings + fibres + value noise (table, boxes)
  kConcrete,  // speckled multi-scale noise (floor)
};

// Parameters drawn once per surface from the scene's random generator.
struct ProceduralTextureParams {
  TextureStyle style = TextureStyle::kWood;
  uint32_t noise_seed = 1;
  double base = 0.5;             // mean brightness
  bool grain_along_u = true;  // wood fibres run along the texture's u (or v) axis
  double ring_spacing_m = 0.006;

  static ProceduralTextureParams Random(TextureStyle style, std::mt19937* rng);
};

// Renders a width x height texture whose texels are texel_m metres apart.
Texture MakeProceduralTexture(int width, int height, double texel_m,
                              const ProceduralTextureParams& params);

// One octave of value noise: random lattice values every cell_u x cell_v texels, upsampled
// bicubically; zero mean, about [-0.5, 0.5].
cv::Mat LatticeNoise(int width, int height, double cell_u_px, double cell_v_px,
                     std::mt19937* rng);

// Loads every image (png/jpg/jpeg/bmp) of a folder as a grey texture, sorted by name.
common::Result<std::vector<Texture>> LoadTextureDir(const std::string& dir);

// A photo texture resized to width x height (tiling is not needed: photos are stretched).
Texture FitPhoto(const Texture& photo, int width, int height);

}  // namespace dslam::tools
