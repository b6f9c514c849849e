// Decode rejects malformed input with a clear message, never crashing.
#include <gtest/gtest.h>

#include <random>

#include "common/wire/codec.h"
#include "common/wire/proto_convert.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

std::string Serialize(const proto::Envelope& e) {
  std::string s;
  e.SerializeToString(&s);
  return s;
}

proto::Envelope EnvelopeOf(const Message& m) {
  auto bytes = Encode(Envelope{kProtocolVersion, 1, 2, m});
  EXPECT_TRUE(bytes.ok());
  proto::Envelope e;
  EXPECT_TRUE(e.ParseFromString(*bytes));
  return e;
}

// The same keyframe with one KeyframeFeature per feature (the form before PackedFeatures).
proto::Envelope WithRepeatedFeatures(const Keyframe& kf) {
  proto::Envelope e = EnvelopeOf(kf);
  proto::Keyframe* k = e.mutable_keyframe();
  k->clear_packed_features();
  for (size_t i = 0; i < kf.features.size(); ++i) {
    const Feature& f = kf.features[i];
    proto::KeyframeFeature* p = k->add_features();
    p->set_px_x(f.px.x());
    p->set_px_y(f.px.y());
    p->set_point_x(f.point_in_kf.x());
    p->set_point_y(f.point_in_kf.y());
    p->set_point_z(f.point_in_kf.z());
    p->set_octave(f.octave);
    const cv::Mat row = kf.descriptors.row(static_cast<int>(i));
    p->set_descriptor_bytes(std::string(row.ptr<char>(), row.total() * row.elemSize()));
  }
  return e;
}

void ExpectError(const proto::Envelope& e, const std::string& substring) {
  auto decoded = Decode(Serialize(e));
  ASSERT_FALSE(decoded.ok()) << "expected an error containing '" << substring << "'";
  EXPECT_NE(decoded.message().find(substring), std::string::npos) << decoded.message();
}

TEST(WireValidation, GarbageAndTruncation) {
  EXPECT_FALSE(Decode("").ok());  // no version, no payload
  auto bytes = Encode(Envelope{kProtocolVersion, 1, 2, testing::MakeTestPoseGraph(2, 5)});
  ASSERT_TRUE(bytes.ok());
  for (size_t cut : {size_t{1}, bytes->size() / 2, bytes->size() - 1})
    EXPECT_FALSE(Decode(std::string_view(*bytes).substr(0, cut)).ok()) << cut;
  std::mt19937 rng(3);
  int decoded_ok = 0;
  for (int i = 0; i < 2000; ++i) {
    std::string junk(1 + rng() % 200, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    decoded_ok += Decode(junk).ok();
  }
  EXPECT_LT(decoded_ok, 20);  // random bytes almost never form a valid envelope
}

TEST(WireValidation, NonFiniteAndBadQuaternion) {
  proto::Envelope e = EnvelopeOf(testing::MakeTestPoseGraph(2, 3));
  e.mutable_pose_graph()->mutable_vertices(1)->mutable_map_from_kf()->set_tx(NAN);
  ExpectError(e, "non-finite");
  e = EnvelopeOf(testing::MakeTestPoseGraph(2, 3));
  e.mutable_pose_graph()->mutable_vertices(1)->mutable_map_from_kf()->set_qw(3.0);
  ExpectError(e, "unit norm");
  e = EnvelopeOf(testing::MakeTestPoseGraph(2, 3));
  e.mutable_pose_graph()->mutable_edges(0)->mutable_from_from_to()->set_scale(-1.0);
  ExpectError(e, "scale");
  e = EnvelopeOf(testing::MakeTestPoseGraph(2, 3));
  e.mutable_pose_graph()->mutable_edges(0)->set_information_upper(3, INFINITY);
  ExpectError(e, "information");
  e.mutable_pose_graph()->mutable_edges(0)->mutable_information_upper()->RemoveLast();
  ExpectError(e, "28 values");
}

TEST(WireValidation, NodeIds) {
  proto::Envelope e = EnvelopeOf(testing::MakeTestLoopClosure(2));
  e.mutable_loop_closure()->set_a(KeyframeId{0, 5}.Packed());
  ExpectError(e, "invalid node id 0");
  // A sub-map's keyframes (map id node + k * 65536) are valid; the node part must be.
  e.mutable_loop_closure()->set_a(KeyframeId{SubmapId(2, 3), 5}.Packed());
  EXPECT_TRUE(Decode(Serialize(e)).ok());
  e.mutable_loop_closure()->set_a(KeyframeId{SubmapId(0, 3), 5}.Packed());
  ExpectError(e, "invalid node id 0");
  e = EnvelopeOf(testing::MakeTestMerge(2));
  e.mutable_merge()->set_peer_node(kMaxNodeId + 1);
  ExpectError(e, "invalid node id");
  e = EnvelopeOf(testing::MakeTestMerge(2));
  e.mutable_merge()->set_peer_address("nocolon");
  ExpectError(e, "host:port");
  e = EnvelopeOf(testing::MakeTestObject(2));
  e.mutable_virtual_object()->set_id(5);  // owner not in the high bits
  ExpectError(e, "owner");
}

TEST(WireValidation, KeyframeSizesAndDescriptors) {
  const Keyframe kf = testing::MakeTestKeyframe(2, 1, 64, 48, 10);
  proto::Envelope e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_camera()->set_width(5000);
  ExpectError(e, "outside 1..4096");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_camera()->set_width(65);
  ExpectError(e, "image size differs");
  e = WithRepeatedFeatures(kf);
  ASSERT_TRUE(Decode(Serialize(e)).ok());  // the older form is still read
  e.mutable_keyframe()->mutable_features(3)->mutable_descriptor_bytes()->pop_back();
  ExpectError(e, "descriptor has 31 bytes, expected 32");
  e = WithRepeatedFeatures(kf);
  e.mutable_keyframe()->mutable_features(2)->set_point_z(NAN);
  ExpectError(e, "non-finite");
  e = WithRepeatedFeatures(kf);
  *e.mutable_keyframe()->mutable_packed_features() = EnvelopeOf(kf).keyframe().packed_features();
  ExpectError(e, "both packed and repeated");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_packed_features()->set_count(11);
  ExpectError(e, "keyframe 2:1");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_packed_features()->mutable_descriptors()->pop_back();
  ExpectError(e, "descriptors");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_depth()->set_encoding(
      static_cast<proto::SemiDenseDepth::Encoding>(9));
  ExpectError(e, "unknown depth encoding 9");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_depth()->set_valid_count(
      e.keyframe().depth().valid_count() + 1);
  ExpectError(e, "keyframe 2:1");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->set_image_jpeg("garbage");
  ExpectError(e, "not a JPEG");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->set_image_png("garbage");  // both forms at once
  ExpectError(e, "both a PNG and a JPEG");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->clear_image_jpeg();  // depth, but no image to hold it
  ExpectError(e, "depth without an image");
  CodecOptions features_only;
  features_only.depth.features_only = true;
  auto slim = Encode(Envelope{kProtocolVersion, 1, 2, kf}, features_only);
  ASSERT_TRUE(slim.ok()) << slim.message();
  proto::Envelope s;
  ASSERT_TRUE(s.ParseFromString(*slim));
  ASSERT_FALSE(s.keyframe().packed_features().depth_sigma().empty());
  e = s;
  e.mutable_keyframe()->mutable_packed_features()->mutable_depth_sigma()->pop_back();
  ExpectError(e, "codes for");
  e = s;
  e.mutable_keyframe()->mutable_packed_features()->set_depth_sigma_min(-1.f);
  ExpectError(e, "range is not finite and positive");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->clear_image_jpeg();
  e.mutable_keyframe()->set_image_png("garbage");
  ExpectError(e, "not a PNG");
  e = EnvelopeOf(kf);  // a JPEG whose header claims a huge image is refused before decoding
  {
    std::string jpeg = e.keyframe().image_jpeg();
    for (size_t at = 2; at + 9 < jpeg.size(); ++at)
      if (static_cast<uint8_t>(jpeg[at]) == 0xff && static_cast<uint8_t>(jpeg[at + 1]) == 0xc0) {
        jpeg[at + 5] = '\xff';  // height high byte
        break;
      }
    e.mutable_keyframe()->set_image_jpeg(jpeg);
  }
  ExpectError(e, "outside 1..4096");
  e = EnvelopeOf(kf);
  e.mutable_keyframe()->mutable_camera()->set_fx(-1);
  ExpectError(e, "focal");
}

TEST(WireValidation, EncodeRejectsUnrepresentableKeyframes) {
  Keyframe kf = testing::MakeTestKeyframe(2, 1, 64, 48, 10);
  kf.descriptors = kf.descriptors.rowRange(0, 5).clone();  // fewer rows than features
  EXPECT_FALSE(Encode(Envelope{kProtocolVersion, 1, 2, kf}).ok());
  kf = testing::MakeTestKeyframe(2, 1, 64, 48, 10);
  kf.image = cv::Mat(48, 64, CV_8UC3);
  EXPECT_FALSE(Encode(Envelope{kProtocolVersion, 1, 2, kf}).ok());
}

}  // namespace
}  // namespace dslam::common
