// Every message survives Encode -> Decode; lossy parts stay within their stated bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/wire/codec.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

template <typename T>
T RoundTrip(const T& message, uint32_t sender = 4, const CodecOptions& options = {}) {
  Envelope in{kProtocolVersion, 77, sender, message};
  auto bytes = Encode(in, options);
  EXPECT_TRUE(bytes.ok()) << bytes.message();
  auto out = Decode(*bytes);
  EXPECT_TRUE(out.ok()) << out.message();
  EXPECT_EQ(out->protocol_version, kProtocolVersion);
  EXPECT_EQ(out->sequence, 77u);
  EXPECT_EQ(out->sender, sender);
  EXPECT_TRUE(std::holds_alternative<T>(out->payload)) << MessageName(out->payload);
  return std::get<T>(out->payload);
}

// Full resolution, every feature, whole-byte descriptors, JPEG q50: the lossy depth codec
// alone.
CodecOptions FullResolution() {
  CodecOptions o;
  o.depth.jpeg_quality = 50;
  o.depth.image_downscale = 1;
  o.depth.depth_downscale = 1;
  o.depth.max_features = 0;
  o.depth.descriptor_bits = 8;
  o.depth.round_feature_geometry = false;
  return o;
}

void ExpectSim3Eq(const Sim3d& a, const Sim3d& b) {
  EXPECT_EQ(a.translation, b.translation);
  EXPECT_NEAR(a.rotation.angularDistance(b.rotation), 0.0, 1e-12);
  EXPECT_EQ(a.scale, b.scale);
}

// The sample keyframe is a function of its arguments: the same seed gives the same image
// and descriptors whatever ran before on the thread, another seed other ones.
TEST(TestMessages, SampleKeyframeDependsOnItsSeedOnly) {
  const Keyframe a = testing::MakeTestKeyframe(1, 2, 160, 120, 40, DescriptorType::kSift, 5);
  cv::Mat scratch(64, 64, CV_32F);
  cv::randu(scratch, 0, 1);  // OpenCV's per-thread RNG moves on
  const Keyframe b = testing::MakeTestKeyframe(1, 2, 160, 120, 40, DescriptorType::kSift, 5);
  const Keyframe c = testing::MakeTestKeyframe(1, 2, 160, 120, 40, DescriptorType::kSift, 6);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.descriptors, c.descriptors, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_INF), 0.0);
}

TEST(WireRoundTrip, Hello) {
  Hello in;
  in.node_id = 12;
  in.role = NodeRole::kEnode;
  in.listen_address = "10.0.0.2:7000";
  in.software = "dslam";
  const Hello out = RoundTrip(in);
  EXPECT_EQ(out.node_id, 12u);
  EXPECT_EQ(out.role, NodeRole::kEnode);
  EXPECT_EQ(out.listen_address, "10.0.0.2:7000");
  EXPECT_EQ(out.software, "dslam");
}

TEST(WireRoundTrip, ControlMessages) {
  HelloAck sent;
  sent.node_id = 100;
  sent.role = NodeRole::kMnode;
  sent.heartbeat_interval_ms = 1000;
  const HelloAck ack = RoundTrip(sent);
  EXPECT_EQ(ack.node_id, 100u);
  EXPECT_EQ(ack.role, NodeRole::kMnode);
  EXPECT_EQ(ack.heartbeat_interval_ms, 1000u);
  const HelloRefuse refuse =
      RoundTrip(HelloRefuse{RefuseReason::kDuplicateNodeId, "node 3 is connected", 1});
  EXPECT_EQ(refuse.reason, RefuseReason::kDuplicateNodeId);
  EXPECT_EQ(refuse.detail, "node 3 is connected");
  EXPECT_EQ(RoundTrip(Heartbeat{123456789}).sent_unix_ns, 123456789u);
  EXPECT_EQ(RoundTrip(Ack{991}).sequence, 991u);
  const Fragment f = RoundTrip(Fragment{5, 10, 4, "abc"});
  EXPECT_EQ(f.message_id, 5u);
  EXPECT_EQ(f.total_bytes, 10u);
  EXPECT_EQ(f.offset, 4u);
  EXPECT_EQ(f.data, "abc");
}

TEST(WireRoundTrip, LoopClosureCommand) {
  const LoopClosureCommand in = testing::MakeTestLoopClosure(2);
  const LoopClosureCommand out = RoundTrip(in);
  EXPECT_EQ(out.a, in.a);
  EXPECT_EQ(out.b, in.b);
  ExpectSim3Eq(out.a_from_b, in.a_from_b);
  EXPECT_EQ(out.inliers, in.inliers);
}

TEST(WireRoundTrip, MergeCommand) {
  const MergeCommand in = testing::MakeTestMerge(2);
  const MergeCommand out = RoundTrip(in);
  EXPECT_EQ(out.peer_node, 2u);
  EXPECT_EQ(out.peer_address, in.peer_address);
  ExpectSim3Eq(out.own_map_from_peer_map, in.own_map_from_peer_map);
  ASSERT_EQ(out.correspondences.size(), in.correspondences.size());
  for (size_t i = 0; i < in.correspondences.size(); ++i) {
    EXPECT_EQ(out.correspondences[i].own, in.correspondences[i].own);
    EXPECT_EQ(out.correspondences[i].peer, in.correspondences[i].peer);
    ExpectSim3Eq(out.correspondences[i].own_from_peer, in.correspondences[i].own_from_peer);
    EXPECT_EQ(out.correspondences[i].inliers, in.correspondences[i].inliers);
  }
  EXPECT_TRUE(out.send_map);
}

TEST(WireRoundTrip, VirtualObject) {
  const VirtualObject in = testing::MakeTestObject(3);
  const VirtualObject out = RoundTrip(in);
  EXPECT_EQ(out.id, in.id);
  EXPECT_EQ(out.owner, 3u);
  EXPECT_EQ(out.anchor, in.anchor);
  ExpectSim3Eq(out.anchor_from_object, in.anchor_from_object);
  EXPECT_EQ(out.size, in.size);
  EXPECT_EQ(out.rgba, in.rgba);
  EXPECT_FALSE(out.removed);
}

TEST(WireRoundTrip, PoseGraph) {
  const PoseGraph in = testing::MakeTestPoseGraph(3, 20);
  const PoseGraph out = RoundTrip(in);
  EXPECT_EQ(out.node, 3u);
  EXPECT_EQ(out.revision, in.revision);
  ASSERT_EQ(out.vertices.size(), 20u);
  ASSERT_EQ(out.edges.size(), 19u);
  for (size_t i = 0; i < in.vertices.size(); ++i) {
    EXPECT_EQ(out.vertices[i].id, in.vertices[i].id);
    ExpectSim3Eq(out.vertices[i].map_from_kf, in.vertices[i].map_from_kf);
  }
  for (size_t i = 0; i < in.edges.size(); ++i) {
    EXPECT_EQ(out.edges[i].from, in.edges[i].from);
    EXPECT_EQ(out.edges[i].to, in.edges[i].to);
    ExpectSim3Eq(out.edges[i].from_from_to, in.edges[i].from_from_to);
    EXPECT_EQ(out.edges[i].information, in.edges[i].information);  // symmetric: exact
  }
}

// Checks a decoded keyframe against the original: lossless parts exact, the image exact
// (PNG) or close (JPEG), depth within the log-quantisation bound, same semi-dense support,
// SIFT components rounded to whole numbers (OpenCV's are whole already).
void ExpectKeyframeClose(const Keyframe& in, const Keyframe& out, bool lossless_image = false) {
  EXPECT_EQ(out.id, in.id);
  EXPECT_EQ(out.timestamp_s, in.timestamp_s);
  ExpectSim3Eq(out.map_from_kf, in.map_from_kf);
  EXPECT_EQ(out.camera.width, in.camera.width);
  EXPECT_EQ(out.camera.fx, in.camera.fx);
  EXPECT_EQ(out.camera.cy, in.camera.cy);
  ASSERT_EQ(out.image.size(), in.image.size());
  if (lossless_image)
    EXPECT_EQ(cv::norm(out.image, in.image, cv::NORM_INF), 0.0);
  else
    EXPECT_GT(cv::PSNR(out.image, in.image), 30.0);
  ASSERT_EQ(out.inv_depth.size(), in.inv_depth.size());
  double d_min, d_max;
  cv::minMaxLoc(in.inv_depth, nullptr, &d_max);
  cv::minMaxLoc(in.inv_depth, &d_min, nullptr, nullptr, nullptr, in.inv_depth > 0);
  const DepthCodecOptions codec;
  const double d_bound =
      LogQuantisationRelativeError(d_min, d_max, 1 << codec.inv_depth_bits) * 1.0001 + 1e-6;
  // Variance: per block the largest relative sigma, rounded up (one code step, over the
  // blocks' range of r; bounded here by the range over all pixels).
  const int b = codec.variance_block;
  cv::Mat r_block = cv::Mat::zeros((in.inv_depth.rows + b - 1) / b, (in.inv_depth.cols + b - 1) / b,
                                   CV_64FC1);
  double r_min = 1e300, r_max = 0;
  for (int y = 0; y < in.inv_depth.rows; ++y)
    for (int x = 0; x < in.inv_depth.cols; ++x) {
      const double di = in.inv_depth.at<float>(y, x), vi = in.variance.at<float>(y, x);
      if (di <= 0 || vi <= 0) continue;
      const double r = std::sqrt(vi) / di;
      r_min = std::min(r_min, r), r_max = std::max(r_max, r);
      r_block.at<double>(y / b, x / b) = std::max(r_block.at<double>(y / b, x / b), r);
    }
  const double r_step = std::expm1(std::log(r_max / r_min) / ((1 << codec.variance_bits) - 2));
  double worst_d = 0;
  for (int y = 0; y < in.inv_depth.rows; ++y) {
    for (int x = 0; x < in.inv_depth.cols; ++x) {
      const float di = in.inv_depth.at<float>(y, x), d = out.inv_depth.at<float>(y, x);
      ASSERT_EQ(di > 0, d > 0) << "support differs at " << x << "," << y;
      if (di <= 0) continue;
      worst_d = std::max(worst_d, double{std::abs(d - di) / di});
      const double vi = in.variance.at<float>(y, x), v = out.variance.at<float>(y, x);
      // Never more confident than sent, never less than the block's least certain pixel.
      EXPECT_GE(v, vi * (1 - d_bound) * (1 - d_bound) * 0.9999) << x << "," << y;
      const double r = r_block.at<double>(y / b, x / b) * (1 + r_step) * d * (1 + 1e-4);
      EXPECT_LE(v, r * r + 1e-12) << x << "," << y;
    }
  }
  EXPECT_LE(worst_d, d_bound);
  EXPECT_GT(worst_d, 0.0);  // it really is quantised
  ASSERT_EQ(out.features.size(), in.features.size());
  for (size_t i = 0; i < in.features.size(); ++i) {
    EXPECT_EQ(out.features[i].px, in.features[i].px);
    EXPECT_EQ(out.features[i].point_in_kf, in.features[i].point_in_kf);
    EXPECT_EQ(out.features[i].angle, in.features[i].angle);
    EXPECT_EQ(out.features[i].octave, in.features[i].octave);
  }
  EXPECT_EQ(out.descriptor_type, in.descriptor_type);
  ASSERT_EQ(out.descriptors.size(), in.descriptors.size());
  ASSERT_EQ(out.descriptors.type(), in.descriptors.type());
  if (in.descriptor_type == DescriptorType::kSift)
    EXPECT_LE(cv::norm(out.descriptors, in.descriptors, cv::NORM_INF), 0.5);
  else
    EXPECT_EQ(cv::norm(out.descriptors, in.descriptors, cv::NORM_INF), 0.0);
}

TEST(WireRoundTrip, KeyframeLosslessImageWhenAsked) {
  const Keyframe in = testing::MakeTestKeyframe(2, 9);
  CodecOptions png = FullResolution();
  png.depth.jpeg_quality = 0;
  ExpectKeyframeClose(in, RoundTrip(in, 2, png), /*lossless_image=*/true);
}

TEST(WireRoundTrip, WholeSiftComponentsAreExact) {
  Keyframe in = testing::MakeTestKeyframe(2, 9);
  in.descriptor_type = DescriptorType::kSift;
  in.descriptors.create(static_cast<int>(in.features.size()), 128, CV_32FC1);
  cv::randu(in.descriptors, 0, 256);
  for (float* v = in.descriptors.ptr<float>(); v != in.descriptors.ptr<float>() + in.descriptors.total(); ++v)
    *v = std::floor(*v);
  const Keyframe out = RoundTrip(in, 2, FullResolution());
  EXPECT_EQ(cv::norm(out.descriptors, in.descriptors, cv::NORM_INF), 0.0);
}

TEST(WireRoundTrip, KeyframeOrb) {
  const Keyframe in = testing::MakeTestKeyframe(2, 9);
  ExpectKeyframeClose(in, RoundTrip(in, 2, FullResolution()));
}

TEST(WireRoundTrip, KeyframeSift) {
  const Keyframe in = testing::MakeTestKeyframe(2, 10, 320, 240, 50, DescriptorType::kSift);
  ExpectKeyframeClose(in, RoundTrip(in, 2, FullResolution()));
}

// The default (compact) wire form: half-resolution image upsampled to the camera size, the
// 300 strongest features with positions within 1/128 px and points within 2^-16 relative,
// SIFT components within 1/14 on the square-root scale (sqrt(v / max), 3 bits), depth
// decimated.
TEST(WireRoundTrip, KeyframeCompactDefaults) {
  Keyframe in = testing::MakeTestKeyframe(2, 12, 640, 480, 600, DescriptorType::kSift);
  const Keyframe out = RoundTrip(in, 2);
  ASSERT_EQ(out.image.size(), in.image.size());
  EXPECT_GT(cv::PSNR(out.image, in.image), 25.0);
  ASSERT_EQ(out.inv_depth.size(), in.inv_depth.size());
  EXPECT_NEAR(cv::countNonZero(out.inv_depth > 0), cv::countNonZero(in.inv_depth > 0) / 4.0,
              cv::countNonZero(in.inv_depth > 0) / 6.0);
  ASSERT_EQ(out.features.size(), 300u);
  std::vector<float> responses;
  for (const Feature& f : in.features) responses.push_back(f.response);
  std::sort(responses.rbegin(), responses.rend());
  double max_component = 0;
  cv::minMaxLoc(in.descriptors, nullptr, &max_component);
  size_t j = 0;
  for (size_t i = 0; i < in.features.size(); ++i) {
    if (in.features[i].response < responses[299]) continue;  // not among the strongest
    ASSERT_LT(j, out.features.size());
    const Feature& a = in.features[i];
    const Feature& b = out.features[j];
    EXPECT_LE((a.px - b.px).cwiseAbs().maxCoeff(), 1.0 / 128 + 1e-4);
    EXPECT_LE((a.point_in_kf - b.point_in_kf).norm(), a.point_in_kf.norm() * 3e-5);
    EXPECT_NEAR(b.response, a.response, std::abs(a.response) * 1e-3);
    for (int k = 0; k < 128; ++k) {
      const double va = in.descriptors.at<float>(static_cast<int>(i), k);
      const double vb = out.descriptors.at<float>(static_cast<int>(j), k);
      ASSERT_LE(std::abs(std::sqrt(va / max_component) - std::sqrt(vb / max_component)),
                1.0 / 14 + 1e-5);
    }
    ++j;
  }
  EXPECT_EQ(j, 300u);
}

TEST(WireRoundTrip, KeyframeWithoutDepthOrFeatures) {
  Keyframe in = testing::MakeTestKeyframe(2, 11, 64, 48, 0, DescriptorType::kNone);
  in.inv_depth = cv::Mat();
  in.variance = cv::Mat();
  const Keyframe out = RoundTrip(in, 2);
  EXPECT_TRUE(out.inv_depth.empty());
  EXPECT_TRUE(out.features.empty());
  EXPECT_GT(cv::PSNR(out.image, in.image), 24.0);  // half-resolution JPEG, upsampled
}

TEST(WireRoundTrip, MapTransfer) {
  MapTransfer in;
  in.node = 2;
  in.keyframes.push_back(testing::MakeTestKeyframe(2, 0, 160, 120, 20));
  in.keyframes.push_back(testing::MakeTestKeyframe(2, 1, 160, 120, 20, DescriptorType::kOrb, 5));
  in.pose_graph = testing::MakeTestPoseGraph(2, 2);
  in.objects.push_back(testing::MakeTestObject(2));
  const MapTransfer out = RoundTrip(in, 2);
  EXPECT_EQ(out.node, 2u);
  ASSERT_EQ(out.keyframes.size(), 2u);
  EXPECT_EQ(out.keyframes[1].features.size(), in.keyframes[1].features.size());
  ASSERT_EQ(out.keyframes[1].image.size(), in.keyframes[1].image.size());
  EXPECT_EQ(out.keyframes[1].descriptors.size(), in.keyframes[1].descriptors.size());
  EXPECT_EQ(out.pose_graph.vertices.size(), 2u);
  ASSERT_EQ(out.objects.size(), 1u);
  EXPECT_EQ(out.objects[0].id, in.objects[0].id);
}

}  // namespace
}  // namespace dslam::common
