// Float image pyramid with central-difference gradients, factor 2 per level (2x2 block
// average, so a level-l pixel centre matches PinholeCamera::Scaled(l)).
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "common/image/interpolation.h"

namespace dslam::common {

// An allocator whose resize() leaves new elements default-initialised (for float and Texel:
// not written): Build fills every element, so zeroing megabytes per frame first is waste.
template <typename T>
struct NoZeroAllocator : std::allocator<T> {
  template <typename U>
  struct rebind {
    using other = NoZeroAllocator<U>;
  };
  NoZeroAllocator() = default;
  template <typename U>
  NoZeroAllocator(const NoZeroAllocator<U>&) noexcept {}
  // Only the value-initialising form is replaced; copies and the rest take the standard
  // placement new (std::allocator_traits falls back to it).
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
};

template <typename T>
using PixelVector = std::vector<T, NoZeroAllocator<T>>;

struct ImageLevel {
  int width = 0;
  int height = 0;
  PixelVector<float> intensity;    // width * height, grey levels 0..255
  PixelVector<Texel> texels;       // intensity + gradient, width * height
  PixelVector<float> gradient_sq;  // gx^2 + gy^2 per pixel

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
