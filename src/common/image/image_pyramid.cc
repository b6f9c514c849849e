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
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      Texel t;
      t.intensity = in[i];
      if (x > 0 && x < w - 1 && y > 0 && y < h - 1) {
        t.gx = 0.5f * (in[i + 1] - in[i - 1]);
        t.gy = 0.5f * (in[i + w] - in[i - w]);
      }
      out[i] = t;
      g2[i] = t.gx * t.gx + t.gy * t.gy;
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
