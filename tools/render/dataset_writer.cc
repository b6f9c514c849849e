#include "render/dataset_writer.h"

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include "common/camera/calibration_io.h"
#include "common/io/trajectory_io.h"
#include "render/rasteriser.h"
#include "render/scene.h"

namespace dslam::tools {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string FrameName(int index) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%06d.png", index);
  return buffer;
}

cv::Mat DepthToPng(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16U);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* in = depth_m.ptr<float>(y);
    uint16_t* row = out.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const double v = std::round(in[x] * kDepthPngScale);
      row[x] = static_cast<uint16_t>(v <= 0 ? 0 : (v > 65535 ? 0 : v));
    }
  }
  return out;
}

uint32_t FrameSeed(uint32_t seed, const std::string& sequence, int frame) {
  std::seed_seq seq{seed, static_cast<uint32_t>(std::hash<std::string>()(sequence) & 0xffffffffu),
                    static_cast<uint32_t>(frame)};
  uint32_t out = 0;
  seq.generate(&out, &out + 1);
  return out;
}

// Renders the frame at t_s; with blur, the mean of sub-frames over 80% of the period.
RenderedFrame RenderAt(Rasteriser* rasteriser, const SequenceSpec& sequence, double t_s,
                       const DatasetOptions& options) {
  if (!options.blur) return rasteriser->Render(WorldFromCam(sequence, t_s));
  constexpr int kSubFrames = 5;
  const double exposure_s = 0.8 / options.fps;
  RenderedFrame mid = rasteriser->Render(WorldFromCam(sequence, t_s));
  cv::Mat sum = mid.intensity.clone();
  for (int k = 0; k < kSubFrames; ++k) {
    if (2 * k == kSubFrames - 1) continue;
    const double dt = (static_cast<double>(k) / (kSubFrames - 1) - 0.5) * exposure_s;
    sum += rasteriser->Render(WorldFromCam(sequence, t_s + dt)).intensity;
  }
  mid.intensity = sum / static_cast<double>(kSubFrames);
  return mid;
}

}  // namespace

common::Status DatasetOptions::Check() const {
  if (out_dir.empty()) return common::Status::Error("--out is required");
  if (!(seconds > 0.0) || seconds > 3600.0) return common::Status::Error("--seconds out of range");
  if (!(fps > 0.0) || fps > 1000.0) return common::Status::Error("--fps out of range");
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    return common::Status::Error("--width/--height out of range");
  }
  if (sensor.noise_sigma < 0.0 || sensor.noise_sigma > 64.0) {
    return common::Status::Error("--noise out of range");
  }
  const auto found = FindSequence(sequence);
  return found.ok() ? common::Status::Ok() : found.status();
}

int DatasetOptions::NumFrames() const {
  return std::max(1, static_cast<int>(std::floor(seconds * fps + 1e-6)));
}

common::Result<DatasetStats> WriteDataset(const DatasetOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  const SequenceSpec sequence = FindSequence(options.sequence).value();
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(options.out_dir) / "rgb", ec);
  if (options.depth) fs::create_directories(fs::path(options.out_dir) / "depth", ec);
  if (ec) return common::Status::Error("cannot create " + options.out_dir + ": " + ec.message());

  const auto start = Clock::now();
  SceneOptions scene_options;
  scene_options.seed = options.seed;
  scene_options.texture_dir = options.texture_dir;
  auto scene = BuildScene(scene_options);
  if (!scene.ok()) return scene.status();
  const common::PinholeCamera camera = DefaultCamera(options.width, options.height);
  DSLAM_RETURN_IF_ERROR(WriteOpenCvYaml(camera, options.out_dir + "/camera.yaml"));
  Rasteriser rasteriser(&scene.value(), camera);
  SensorOptions sensor = options.sensor;
  sensor.seed = options.seed;

  std::ofstream rgb_txt(options.out_dir + "/rgb.txt");
  std::ofstream depth_txt;
  if (options.depth) depth_txt.open(options.out_dir + "/depth.txt");
  if (!rgb_txt || (options.depth && !depth_txt)) {
    return common::Status::Error("cannot write the index files in " + options.out_dir);
  }
  const std::string header = "# file: '" + sequence.name + "' rendered by dslam-render, seed " +
                             std::to_string(options.seed) + "\n# timestamp filename\n";
  rgb_txt << "# grey images (8-bit)\n" << header;
  if (options.depth) depth_txt << "# depth maps (16-bit, 5000 per metre, 0 = none)\n" << header;

  common::Trajectory trajectory;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  DatasetStats stats;
  const int frames = options.NumFrames();
  for (int i = 0; i < frames; ++i) {
    const double t = i / options.fps;
    const std::clock_t render_start = std::clock();
    const RenderedFrame frame = RenderAt(&rasteriser, sequence, t, options);
    const cv::Mat grey =
        ApplySensor(frame.intensity, t, FrameSeed(options.seed, sequence.name, i), sensor);
    stats.render_seconds += static_cast<double>(std::clock() - render_start) / CLOCKS_PER_SEC;
    const std::string name = FrameName(i);
    if (!cv::imwrite(options.out_dir + "/rgb/" + name, grey, png_params)) {
      return common::Status::Error("cannot write " + options.out_dir + "/rgb/" + name);
    }
    char stamp[32];
    const double stamp_s = sequence.time_offset_s + t;
    std::snprintf(stamp, sizeof(stamp), "%.6f", stamp_s);
    rgb_txt << stamp << " rgb/" << name << "\n";
    if (options.depth) {
      if (!cv::imwrite(options.out_dir + "/depth/" + name, DepthToPng(frame.depth_m), png_params)) {
        return common::Status::Error("cannot write " + options.out_dir + "/depth/" + name);
      }
      depth_txt << stamp << " depth/" << name << "\n";
    }
    trajectory.push_back({stamp_s, WorldFromCam(sequence, t)});
    if (options.progress && (i % 10 == 9 || i + 1 == frames)) {
      std::fprintf(stderr, "\r%s: frame %d/%d (%.1f frames/s rendering)", sequence.name.c_str(),
                   i + 1, frames, (i + 1) / std::max(stats.render_seconds, 1e-9));
      if (i + 1 == frames) std::fprintf(stderr, "\n");
    }
  }
  rgb_txt.close();
  if (!rgb_txt) return common::Status::Error("cannot write rgb.txt in " + options.out_dir);
  DSLAM_RETURN_IF_ERROR(WriteTumTrajectory(trajectory, options.out_dir + "/groundtruth.txt"));
  DSLAM_RETURN_IF_ERROR(WriteRelativePoses(options, options.out_dir + "/relative_poses.json"));
  DSLAM_RETURN_IF_ERROR(WriteReadme(options, options.out_dir + "/README.md"));
  stats.frames = frames;
  stats.total_seconds = Seconds(start, Clock::now());
  return stats;
}

}  // namespace dslam::tools
