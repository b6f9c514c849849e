#include "test_messages.h"

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace dslam::common::testing {

Sim3d MakeTestSim3(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Quaterniond q(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized());
  return Sim3d(q, Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0, 0.5 + 0.5 * (u(rng) + 1.0));
}

Keyframe MakeTestKeyframe(uint32_t node, uint32_t local, int width, int height, int features,
                          DescriptorType type, uint32_t seed) {
  std::mt19937 rng(seed);
  cv::RNG pixels(seed);  // OpenCV's fills from the seed too, not from its per-thread RNG
  Keyframe kf;
  kf.id = {node, local};
  kf.timestamp_s = 1000.0 + local * 0.5;
  kf.map_from_kf = MakeTestSim3(seed + 7);
  kf.camera.width = width;
  kf.camera.height = height;
  kf.camera.fx = kf.camera.fy = 0.8 * width;
  kf.camera.cx = width / 2.0;
  kf.camera.cy = height / 2.0;

  // Texture: smooth shading, blocks and discs (like a table with objects), mild noise.
  cv::Mat image(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at<uint8_t>(y, x) = static_cast<uint8_t>(90 + 60 * std::sin(x * 0.01) * std::cos(y * 0.013));
  std::uniform_int_distribution<int> px(0, width - 1), py(0, height - 1), grey(0, 255);
  for (int i = 0; i < 40; ++i) {
    const cv::Point p(px(rng), py(rng));
    cv::rectangle(image, p, p + cv::Point(20 + px(rng) % 60, 20 + py(rng) % 60), grey(rng),
                  cv::FILLED);
    cv::circle(image, cv::Point(px(rng), py(rng)), 5 + px(rng) % 30, grey(rng), cv::FILLED);
  }
  cv::Mat noise(height, width, CV_8UC1);
  pixels.fill(noise, cv::RNG::NORMAL, 0, 1);
  kf.image = image + noise;

  // Semi-dense: strongest-gradient pixels, smooth inverse depth of a tilted plane + bumps.
  // (on a slightly smoothed image, as the tracker's pyramid does: edges form bands)
  cv::Mat smooth, gx, gy, magnitude;
  cv::GaussianBlur(kf.image, smooth, cv::Size(5, 5), 1.5);
  cv::Sobel(smooth, gx, CV_32F, 1, 0);
  cv::Sobel(smooth, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  cv::Mat sorted = magnitude.reshape(1, 1).clone();
  cv::sort(sorted, sorted, cv::SORT_EVERY_ROW | cv::SORT_DESCENDING);
  const float threshold = sorted.at<float>(0, static_cast<int>(0.15 * width * height));
  kf.inv_depth = cv::Mat::zeros(height, width, CV_32FC1);
  kf.variance = cv::Mat::zeros(height, width, CV_32FC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (magnitude.at<float>(y, x) <= threshold) continue;
      const float d = 0.4f + 0.8f * x / width + 0.3f * y / height +
                      0.1f * std::sin(x * 0.05f) * std::cos(y * 0.04f);
      kf.inv_depth.at<float>(y, x) = d;
      kf.variance.at<float>(y, x) = 1e-3f * d * d * (1.f + 0.5f * std::sin(y * 0.1f));
    }
  }

  std::uniform_real_distribution<float> uf(0.f, 1.f);
  kf.descriptor_type = type;
  const int cols = type == DescriptorType::kSift ? 128 : 32;
  kf.descriptors = cv::Mat(features, cols, type == DescriptorType::kSift ? CV_32F : CV_8U);
  if (features > 0) pixels.fill(kf.descriptors, cv::RNG::UNIFORM, 0, 255);
  for (int i = 0; i < features; ++i) {
    Feature f;
    f.px = {uf(rng) * (width - 1), uf(rng) * (height - 1)};
    f.point_in_kf = {uf(rng) - 0.5f, uf(rng) - 0.5f, 1.f + 2.f * uf(rng)};
    f.size = 31.f;
    f.angle = 360.f * uf(rng);
    f.response = uf(rng);
    f.octave = i % 4;
    kf.features.push_back(f);
  }
  if (type == DescriptorType::kNone) kf.descriptors = cv::Mat();
  return kf;
}

PoseGraph MakeTestPoseGraph(uint32_t node, int vertices, uint32_t seed) {
  PoseGraph g;
  g.node = node;
  g.revision = 7;
  for (int i = 0; i < vertices; ++i)
    g.vertices.push_back({{node, static_cast<uint32_t>(i)}, MakeTestSim3(seed + i)});
  for (int i = 0; i + 1 < vertices; ++i) {
    PoseGraphEdge e;
    e.from = {node, static_cast<uint32_t>(i)};
    e.to = {node, static_cast<uint32_t>(i + 1)};
    e.from_from_to = MakeTestSim3(seed + 1000 + i);
    Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Random();
    const Matrix7d m = a * a.transpose() + Matrix7d::Identity() * (i + 1);
    e.information = 0.5 * (m + m.transpose());  // exactly symmetric
    g.edges.push_back(e);
  }
  return g;
}

LoopClosureCommand MakeTestLoopClosure(uint32_t node) {
  return {{node, 3}, {node, 42}, MakeTestSim3(99), 57};
}

MergeCommand MakeTestMerge(uint32_t peer) {
  MergeCommand m;
  m.peer_node = peer;
  m.peer_address = "127.0.0.1:6001";
  m.own_map_from_peer_map = MakeTestSim3(5);
  m.correspondences.push_back({{1, 10}, {peer, 20}, MakeTestSim3(6), 130});
  m.correspondences.push_back({{1, 11}, {peer, 25}, MakeTestSim3(8), 45});
  m.send_map = true;
  return m;
}

VirtualObject MakeTestObject(uint32_t owner) {
  VirtualObject o;
  o.id = (uint64_t{owner} << 32) | 3;
  o.owner = owner;
  o.anchor = {owner, 12};
  o.anchor_from_object = MakeTestSim3(17);
  o.size = 0.1;
  o.rgba = 0xff0000ffu;
  return o;
}

double SemiDenseFraction(const Keyframe& keyframe) {
  if (keyframe.inv_depth.empty()) return 0.0;
  return static_cast<double>(cv::countNonZero(keyframe.inv_depth > 0)) /
         (keyframe.inv_depth.rows * keyframe.inv_depth.cols);
}

}  // namespace dslam::common::testing
