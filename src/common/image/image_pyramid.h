// Float image pyramid with central-difference gradients, factor 2 per level (2x2 block
// average, so a level-l pixel centre matches PinholeCamera::Scaled(l)).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/image/interpolation.h"

namespace dslam::common {

struct ImageLevel {
  int width = 0;
  int height = 0;
  std::vector<float> intensity;  // width * height, grey levels 0..255
  std::vector<Texel> texels;     // intensity + gradient, width * height
  std::vector<float> gradient_sq;  // gx^2 + gy^2 per pixel

  float At(int x, int y) const { return intensity[y * width + x]; }
  const Texel& TexelAt(int x, int y) const { return texels[y * width + x]; }
};

class ImagePyramid {
 public:
  ImagePyramid() = default;
  // Builds `levels` levels from an 8-bit grey image. Storage is reused when the size and
  // number of levels do not change, so rebuilding every frame does not allocate.
  ImagePyramid(const cv::Mat& grey8, int levels) { Build(grey8, levels); }
  void Build(const cv::Mat& grey8, int levels);

  int num_levels() const { return static_cast<int>(levels_.size()); }
  const ImageLevel& level(int l) const { return levels_[l]; }

 private:
  std::vector<ImageLevel> levels_;
};

// Fills texels and gradient_sq of a level from its intensity (zero gradient on the border).
void ComputeGradients(ImageLevel* level);

}  // namespace dslam::common
