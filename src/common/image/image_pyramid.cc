#include "common/image/image_pyramid.h"

#include <glog/logging.h>

namespace dslam::common {

void ComputeGradients(ImageLevel* level) {
  const int w = level->width, h = level->height;
  level->texels.resize(static_cast<size_t>(w) * h);
  level->gradient_sq.resize(static_cast<size_t>(w) * h);
  const float* in = level->intensity.data();
  Texel* out = level->texels.data();
  float* g2 = level->gradient_sq.data();
  // Border pixels: intensity, zero gradient; the interior without a per-pixel branch.
  auto border = [&](size_t i) {
    out[i].intensity = in[i];
    out[i].gx = out[i].gy = out[i].pad = 0.f;
    g2[i] = 0.f;
  };
  for (int x = 0; x < w; ++x) {
    border(x);
    border(static_cast<size_t>(h - 1) * w + x);
  }
  for (int y = 1; y < h - 1; ++y) {
    const size_t row = static_cast<size_t>(y) * w;
    border(row);
    border(row + w - 1);
    for (size_t i = row + 1; i < row + w - 1; ++i) {
      const float gx = 0.5f * (in[i + 1] - in[i - 1]);
      const float gy = 0.5f * (in[i + w] - in[i - w]);
      out[i].intensity = in[i];
      out[i].gx = gx;
      out[i].gy = gy;
      out[i].pad = 0.f;
      g2[i] = gx * gx + gy * gy;
    }
  }
}

void ImagePyramid::Build(const cv::Mat& grey8, int levels) {
  CHECK_EQ(grey8.type(), CV_8UC1) << "ImagePyramid needs an 8-bit grey image";
  CHECK_GE(levels, 1);
  levels_.resize(levels);
  for (int l = 0; l < levels; ++l) {
    ImageLevel& lev = levels_[l];
    lev.width = grey8.cols >> l;
    lev.height = grey8.rows >> l;
    CHECK_GE(lev.width, 4) << "too many pyramid levels for the image size";
    CHECK_GE(lev.height, 4) << "too many pyramid levels for the image size";
    lev.intensity.resize(static_cast<size_t>(lev.width) * lev.height);
    if (l == 0) {
      for (int y = 0; y < lev.height; ++y) {
        const uint8_t* row = grey8.ptr<uint8_t>(y);
        float* dst = lev.intensity.data() + static_cast<size_t>(y) * lev.width;
        for (int x = 0; x < lev.width; ++x) dst[x] = row[x];
      }
    } else {
      const ImageLevel& prev = levels_[l - 1];
      for (int y = 0; y < lev.height; ++y) {
        const float* r0 = prev.intensity.data() + static_cast<size_t>(2 * y) * prev.width;
        const float* r1 = r0 + prev.width;
        float* dst = lev.intensity.data() + static_cast<size_t>(y) * lev.width;
        for (int x = 0; x < lev.width; ++x)
          dst[x] = 0.25f * (r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1]);
      }
    }
    ComputeGradients(&lev);
  }
}

}  // namespace dslam::common
