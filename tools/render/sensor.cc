#include "render/sensor.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace dslam::tools {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr int kNoiseTableSize = 1 << 20;

// Unit Gaussian samples drawn once (fixed seed); each image row reads a run of them from
// an offset drawn per frame and row, which is much faster than sampling every pixel.
const std::vector<float>& NoiseTable() {
  static const std::vector<float> table = [] {
    std::mt19937 rng(0x6e6f6973u);
    std::normal_distribution<float> unit(0.0f, 1.0f);
    std::vector<float> t(kNoiseTableSize);
    for (float& v : t) v = unit(rng);
    return t;
  }();
  return table;
}

}  // namespace

double ExposureGain(const SensorOptions& options, double t_s) {
  if (!options.exposure_drift) return 1.0;
  std::mt19937 rng(options.seed ^ 0x5eedu);
  std::uniform_real_distribution<double> phase(0.0, kTwoPi);
  const double p1 = phase(rng), p2 = phase(rng);
  return 1.0 + 0.12 * std::sin(kTwoPi * t_s / 23.0 + p1) + 0.05 * std::sin(kTwoPi * t_s / 7.3 + p2);
}

cv::Mat ApplySensor(const cv::Mat& intensity, double t_s, uint32_t frame_seed,
                    const SensorOptions& options) {
  CV_Assert(intensity.type() == CV_32F);
  const float gain = static_cast<float>(255.0 * ExposureGain(options, t_s));
  const float cx = 0.5f * (intensity.cols - 1), cy = 0.5f * (intensity.rows - 1);
  const float inv_r2_max = 1.0f / (cx * cx + cy * cy);
  std::mt19937 rng(frame_seed);
  std::uniform_int_distribution<int> offset(0, kNoiseTableSize - 1);
  const std::vector<float>& table = NoiseTable();
  const auto sigma = static_cast<float>(options.noise_sigma);
  const bool add_noise = options.noise_sigma > 0.0;
  cv::Mat out(intensity.size(), CV_8U);
  for (int y = 0; y < intensity.rows; ++y) {
    const float* in = intensity.ptr<float>(y);
    uint8_t* row = out.ptr<uint8_t>(y);
    const float dy2 = (y - cy) * (y - cy);
    int n = offset(rng);
    for (int x = 0; x < intensity.cols; ++x) {
      float v = in[x] * gain;
      if (options.vignetting) v *= 1.0f - 0.35f * ((x - cx) * (x - cx) + dy2) * inv_r2_max;
      if (add_noise) {
        v += sigma * table[n];
        n = (n + 1) & (kNoiseTableSize - 1);
      }
      row[x] = static_cast<uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
    }
  }
  return out;
}

}  // namespace dslam::tools
