// Sensor model applied to rendered radiance: slow exposure drift, vignetting, Gaussian
// read noise, quantisation to 8-bit grey. Deterministic given the noise seed.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace dslam::tools {

struct SensorOptions {
  double noise_sigma = 1.0;  // grey levels
  bool exposure_drift = false;
  bool vignetting = false;
  uint32_t seed = 1;  // drift phase
};

// Multiplicative exposure gain at time t_s (1 when drift is off).
double ExposureGain(const SensorOptions& options, double t_s);

// intensity: CV_32F radiance in about [0, 1]. Returns CV_8U.
cv::Mat ApplySensor(const cv::Mat& intensity, double t_s, uint32_t frame_seed,
                    const SensorOptions& options);

}  // namespace dslam::tools
