#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/io/pixel_format.h"
#include "common/io/ply_io.h"
#include "common/io/sequence_reader.h"
#include "common/io/trajectory_io.h"
#include "common/io/v4l2_camera.h"
#include "support/test_data.h"

namespace fs = std::filesystem;

namespace dslam::common {
namespace {

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("dslam_io_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

TEST(TrajectoryIo, TumRoundTrip) {
  Trajectory t;
  for (int i = 0; i < 5; ++i)
    t.push_back({1.5 + i * 0.033,
                 Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY())),
                         Eigen::Vector3d(i, -i * 0.5, 0.25))});
  const std::string path = (TempDir("tum") / "t.tum").string();
  ASSERT_TRUE(WriteTumTrajectory(t, path).ok());
  auto back = ReadTumTrajectory(path);
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back->size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR((*back)[i].timestamp_s, t[i].timestamp_s, 1e-6);
    EXPECT_TRUE((*back)[i].world_from_cam.ToMatrix().isApprox(t[i].world_from_cam.ToMatrix(), 1e-8));
  }
}

TEST(TrajectoryIo, MalformedLinesAreReportedWithLineNumber) {
  const fs::path dir = TempDir("bad");
  std::ofstream(dir / "bad.tum") << "# header\n0 1 2 3 0 0 0 1\n1 2 3\n";
  auto r = ReadTumTrajectory((dir / "bad.tum").string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find(":3:"), std::string::npos) << r.message();
  std::ofstream(dir / "nan.tum") << "0 nan 2 3 0 0 0 1\n";
  EXPECT_FALSE(ReadTumTrajectory((dir / "nan.tum").string()).ok());
}

TEST(TrajectoryIo, ReadsKittiWithTimes) {
  DSLAM_REQUIRE_SHARED_DATA("kitti07_0-99");
  const std::string k = testing::SharedDataDir() + "/kitti07_0-99";
  auto t = ReadKittiPoses(k + "/poses.txt", k + "/times.txt");
  ASSERT_TRUE(t.ok()) << t.message();
  ASSERT_EQ(t->size(), 100u);
  EXPECT_NEAR((*t)[1].timestamp_s, 0.1038752, 1e-9);
  EXPECT_NEAR((*t)[1].world_from_cam.translation.z(), 0.09154274, 1e-9);
  EXPECT_TRUE((*t)[0].world_from_cam.ToMatrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
}

TEST(TrajectoryIo, ReadsEurocGroundTruthWFirst) {
  DSLAM_REQUIRE_SHARED_DATA("euroc_v101_micro");
  auto t = ReadEurocGroundTruth(testing::SharedDataDir() + "/euroc_v101_micro/groundtruth_body.txt");
  ASSERT_TRUE(t.ok()) << t.message();
  ASSERT_GT(t->size(), 10u);
  const auto& q = (*t)[0].world_from_cam.rotation;
  EXPECT_NEAR(q.w(), 0.4259596512, 1e-6);
  EXPECT_NEAR(q.x(), 0.6262011737, 1e-6);
  EXPECT_NEAR((*t)[0].timestamp_s, 1403715274.312143104, 1e-3);
}

TEST(PlyIo, RoundTrip) {
  std::vector<ColoredPoint> pts(3);
  pts[1].position = {1, 2, 3};
  pts[2].r = 7;
  const std::string path = (TempDir("ply") / "m.ply").string();
  ASSERT_TRUE(WritePly(pts, path).ok());
  auto back = ReadPly(path);
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[1].position, pts[1].position);
  EXPECT_EQ((*back)[2].r, 7);
}

TEST(SequenceReader, KittiFirstLastAndTimes) {
  DSLAM_REQUIRE_SHARED_DATA("kitti07_0-99");
  SequenceOptions o{"kitti", testing::SharedDataDir() + "/kitti07_0-99", 10, 14};
  auto r = OpenSequence(o);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ((*r)->size(), 5);
  EXPECT_EQ((*r)->image_size(), cv::Size(1226, 370));
  int n = 0;
  double last_t = -1;
  while (true) {
    auto f = (*r)->Next();
    ASSERT_TRUE(f.ok()) << f.message();
    if (!f->has_value()) break;
    EXPECT_EQ((*f)->image.type(), CV_8UC1);
    EXPECT_GT((*f)->timestamp_s, last_t);
    last_t = (*f)->timestamp_s;
    ++n;
  }
  EXPECT_EQ(n, 5);
}

// --stride 3 from frame 10 to 20: frames 10, 13, 16, 19 with their own timestamps; the
// index stays the position after --first (0, 3, 6, 9), so outputs keyed by index still
// find the frame in the whole sequence.
TEST(SequenceReader, StrideKeepsTimestampsAndIndices) {
  DSLAM_REQUIRE_SHARED_DATA("kitti07_0-99");
  const std::string dir = testing::SharedDataDir() + "/kitti07_0-99";
  SequenceOptions all{"kitti", dir, 10, 20};
  SequenceOptions strided{"kitti", dir, 10, 20, 3};
  auto a = OpenSequence(all);
  auto s = OpenSequence(strided);
  ASSERT_TRUE(a.ok() && s.ok());
  EXPECT_EQ((*s)->size(), 4);
  std::vector<Frame> every;
  while (true) {
    auto f = (*a)->Next();
    ASSERT_TRUE(f.ok());
    if (!f->has_value()) break;
    every.push_back(**f);
  }
  ASSERT_EQ(every.size(), 11u);
  int n = 0;
  while (true) {
    auto f = (*s)->Next();
    ASSERT_TRUE(f.ok()) << f.message();
    if (!f->has_value()) break;
    EXPECT_EQ((*f)->index, 3 * n);
    EXPECT_EQ((*f)->timestamp_s, every[3 * n].timestamp_s);
    EXPECT_EQ(cv::norm((*f)->image, every[3 * n].image, cv::NORM_INF), 0.0);
    ++n;
  }
  EXPECT_EQ(n, 4);
  EXPECT_FALSE(OpenSequence({"kitti", dir, 0, -1, 0}).ok());
}

TEST(SequenceReader, EurocTumAndFolder) {
  DSLAM_REQUIRE_SHARED_DATA("euroc_v101_micro");
  auto e = OpenSequence({"euroc", testing::SharedDataDir() + "/euroc_v101_micro"});
  ASSERT_TRUE(e.ok()) << e.message();
  EXPECT_EQ((*e)->size(), 95);
  auto f = (*e)->Next();
  ASSERT_TRUE(f.ok() && f->has_value());
  EXPECT_NEAR((*f)->timestamp_s, 1403715273.262142976, 1e-3);

  // TUM layout and plain folder made from two images.
  const fs::path dir = TempDir("tum_seq");
  fs::create_directories(dir / "rgb");
  cv::Mat img(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::imwrite((dir / "rgb" / "a.png").string(), img);
  cv::imwrite((dir / "rgb" / "b.png").string(), img);
  std::ofstream(dir / "rgb.txt") << "# comment\n0.5 rgb/a.png\n0.6 rgb/b.png\n";
  auto tum = OpenSequence({"tum", dir.string()});
  ASSERT_TRUE(tum.ok()) << tum.message();
  auto f0 = (*tum)->Next();
  ASSERT_TRUE(f0.ok() && f0->has_value());
  EXPECT_EQ((*f0)->image.channels(), 1);
  EXPECT_DOUBLE_EQ((*f0)->timestamp_s, 0.5);
  auto folder = OpenSequence({"folder", (dir / "rgb").string()});
  ASSERT_TRUE(folder.ok());
  EXPECT_EQ((*folder)->size(), 2);
}

TEST(SequenceReader, ClearErrors) {
  EXPECT_FALSE(OpenSequence({"tum", "/nonexistent"}).ok());
  const fs::path dir = TempDir("empty");
  auto r = OpenSequence({"tum", dir.string()});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("rgb.txt"), std::string::npos);
  EXPECT_FALSE(OpenSequence({"bogus", dir.string()}).ok());
  std::ofstream(dir / "rgb.txt") << "0.1 missing.png\n";
  EXPECT_FALSE(OpenSequence({"tum", dir.string()}).ok());
}

TEST(PixelFormat, YuyvTakesLuma) {
  // 4x2 image: Y values 0..7, chroma 200.
  std::vector<uint8_t> buf;
  for (int i = 0; i < 8; ++i) {
    buf.push_back(static_cast<uint8_t>(i * 10));
    buf.push_back(200);
  }
  auto g = ConvertToGrey(PixelFormat::kYuyv, buf.data(), buf.size(), 4, 2);
  ASSERT_TRUE(g.ok()) << g.message();
  EXPECT_EQ(g->at<uint8_t>(1, 3), 70);
  EXPECT_FALSE(ConvertToGrey(PixelFormat::kYuyv, buf.data(), buf.size() - 1, 4, 2).ok());
}

TEST(PixelFormat, GreyWithStrideAndMjpeg) {
  std::vector<uint8_t> buf = {1, 2, 0, 3, 4, 0};  // 2x2 with stride 3
  auto g = ConvertToGrey(PixelFormat::kGrey, buf.data(), buf.size(), 2, 2, 3);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->at<uint8_t>(1, 1), 4);
  cv::Mat img(16, 24, CV_8UC1, cv::Scalar(128));
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", img, jpeg));
  auto m = ConvertToGrey(PixelFormat::kMjpeg, jpeg.data(), jpeg.size(), 24, 16);
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_NEAR(m->at<uint8_t>(8, 8), 128, 2);
  EXPECT_FALSE(ConvertToGrey(PixelFormat::kMjpeg, jpeg.data(), 10, 24, 16).ok());
}

TEST(V4l2Camera, MissingDeviceIsAClearError) {
  auto cam = V4l2Camera::Open({"/dev/dslam-no-such-camera"});
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.message().find("/dev/dslam-no-such-camera"), std::string::npos);
}

TEST(V4l2Camera, ADeviceThatIsNotACameraIsAClearError) {
  if (!fs::exists("/dev/null")) GTEST_SKIP() << "no /dev/null";
  auto cam = V4l2Camera::Open({"/dev/null"});
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.message().find("/dev/null is not a V4L2 camera"), std::string::npos) << cam.message();
}

TEST(V4l2Camera, StreamsFromARealDevice) {
  if (!fs::exists("/dev/video0")) GTEST_SKIP() << "no /dev/video0 on this machine";
  auto cam = V4l2Camera::Open({"/dev/video0"});
  ASSERT_TRUE(cam.ok()) << cam.message();
  auto f = (*cam)->Next();
  ASSERT_TRUE(f.ok()) << f.message();
  ASSERT_TRUE(f->has_value());
  EXPECT_EQ((*f)->image.type(), CV_8UC1);
}

}  // namespace
}  // namespace dslam::common
