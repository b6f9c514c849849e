// dslam-inspect on rendered keyframes with exact depth: the keyframe file round trip, the
// inverse-depth panel against ground truth, the pair picture, and clear errors on bad files.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/wire/keyframe_file.h"
#include "inspect/keyframe_inspect.h"
#include "inspect/merge_pairs.h"
#include "render/paths.h"
#include "support/rendered_keyframe.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;

class InspectTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("inspect_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    camera_ = DefaultCamera(640, 480);
    auto scene = BuildScene({});
    ASSERT_TRUE(scene.ok()) << scene.message();
    scene_ = std::make_unique<Scene>(std::move(*scene));
  }
  void TearDown() override { fs::remove_all(dir_); }

  common::Keyframe Render(const std::string& sequence, double t, common::KeyframeId id) {
    Rasteriser r(scene_.get(), camera_);
    auto spec = FindSequence(sequence);
    CHECK(spec.ok());
    return testing::RenderedKeyframe(r, camera_, WorldFromCam(*spec, t), id);
  }

  // Runs dslam-inspect; returns its exit code, stderr in *err.
  int Inspect(const std::string& args, std::string* err) {
    const std::string log = (dir_ / "inspect.err").string();
    const std::string cmd = std::string(DSLAM_BINARY_DIR) + "/bin/dslam-inspect " + args +
                            " > /dev/null 2> " + log;
    const int rc = std::system(cmd.c_str());
    std::ifstream in(log);
    err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }

  fs::path dir_;
  common::PinholeCamera camera_;
  std::unique_ptr<Scene> scene_;
};

// Inverts cv::COLORMAP_JET by the nearest of its 256 colours.
std::vector<int> JetIndices(const cv::Mat& bgr, const cv::Mat& mask) {
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(ramp, lut, cv::COLORMAP_JET);
  std::vector<int> out;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      int best = 0, best_d = 1 << 30;
      for (int i = 0; i < 256; ++i) {
        const cv::Vec3b l = lut.at<cv::Vec3b>(0, i);
        const int d = (c[0] - l[0]) * (c[0] - l[0]) + (c[1] - l[1]) * (c[1] - l[1]) +
                      (c[2] - l[2]) * (c[2] - l[2]);
        if (d < best_d) best_d = d, best = i;
      }
      out.push_back(best);
    }
  return out;
}

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size();
  mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

TEST_F(InspectTest, InverseDepthPanelCorrelatesWithGroundTruthDepth) {
  const common::Keyframe kf = Render("S01-A-0", 2.0, {1, 7});
  const std::string file = (dir_ / common::KeyframeFileName(kf.id)).string();
  EXPECT_EQ(common::KeyframeFileName(kf.id), "1_000007.dkf");
  ASSERT_TRUE(common::WriteKeyframeFile(kf, file).ok());
  // The file keeps the image exactly and the depth to 16-bit log precision.
  auto back = common::ReadKeyframeFile(file);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->id, kf.id);
  EXPECT_EQ(cv::norm(back->image, kf.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(back->features.size(), kf.features.size());
  ASSERT_EQ(cv::countNonZero(back->inv_depth > 0), cv::countNonZero(kf.inv_depth > 0));
  cv::Mat rel;
  cv::absdiff(back->inv_depth, kf.inv_depth, rel);
  cv::divide(rel, kf.inv_depth + 1e-9f, rel);
  double max_rel = 0;
  cv::minMaxLoc(rel, nullptr, &max_rel, nullptr, nullptr, kf.inv_depth > 0);
  EXPECT_LT(max_rel, 1e-4);

  const std::string png = (dir_ / "kf.png").string();
  std::string err;
  ASSERT_EQ(Inspect("--keyframe " + file + " --out " + png, &err), 0) << err;
  const cv::Mat out = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_EQ(out.cols, 3 * kf.image.cols);
  ASSERT_GT(out.rows, kf.image.rows);
  // The middle panel: depth pixels coloured, the others black.
  const cv::Mat panel = out(cv::Rect(kf.image.cols, 0, kf.image.cols, kf.image.rows));
  cv::Mat grey;
  cv::cvtColor(panel, grey, cv::COLOR_BGR2GRAY);
  const cv::Mat has_depth = kf.inv_depth > 0;
  EXPECT_EQ(cv::countNonZero(grey(cv::Rect(0, 0, grey.cols, grey.rows)) & ~has_depth), 0);
  const std::vector<int> index = JetIndices(panel, has_depth);
  std::vector<double> shown, truth;
  const PanelRange range = InverseDepthRange(*back);
  size_t k = 0;
  for (int y = 0; y < kf.image.rows; ++y)
    for (int x = 0; x < kf.image.cols; ++x) {
      if (!has_depth.at<uint8_t>(y, x)) continue;
      const double inv_depth = kf.inv_depth.at<float>(y, x);
      const int i = index[k++];
      if (inv_depth < range.lo || inv_depth > range.hi) continue;  // clamped to the ends
      shown.push_back(i);
      truth.push_back(inv_depth);
    }
  ASSERT_GT(shown.size(), 5000u);
  EXPECT_GT(Correlation(shown, truth), 0.99);
}

TEST_F(InspectTest, PairShowsInliersAndOutliersOfOverlappingKeyframes) {
  const common::Keyframe a = Render("S01-A-0", 2.0, {1, 0});
  const common::Keyframe b = Render("S01-A-P20", 2.1, {2, 0});
  auto pair = InspectPair(a, b);
  ASSERT_TRUE(pair.ok()) << pair.message();
  ASSERT_TRUE(pair->ransac_ok) << pair->ransac_message;
  EXPECT_GT(pair->inliers, 20);
  EXPECT_LE(pair->inliers, pair->matches);
  // The estimate is the true relative pose (keyframe poses are metric ground truth).
  const common::Sim3d truth = b.map_from_kf.Inverse() * a.map_from_kf;
  EXPECT_LT((truth.Inverse() * pair->b_from_a).translation.norm(), 0.02);
  EXPECT_EQ(pair->image.cols, a.image.cols + b.image.cols);
  // Green inlier lines are drawn.
  cv::Mat green;
  cv::inRange(pair->image, cv::Scalar(40, 200, 40), cv::Scalar(80, 240, 80), green);
  EXPECT_GT(cv::countNonZero(green), 100);

  // Through the tool, from files.
  const std::string fa = (dir_ / "a.dkf").string(), fb = (dir_ / "b.dkf").string();
  ASSERT_TRUE(common::WriteKeyframeFile(a, fa).ok());
  ASSERT_TRUE(common::WriteKeyframeFile(b, fb).ok());
  std::string err;
  ASSERT_EQ(Inspect("--pair " + fa + "," + fb + " --out " + (dir_ / "pair.png").string(), &err), 0)
      << err;
  EXPECT_TRUE(fs::exists(dir_ / "pair.png"));
}

TEST_F(InspectTest, MergeModeFindsThePairOfTheEventLogInTheDumpFolders) {
  const common::Keyframe a = Render("S01-A-0", 2.0, {1, 3});
  const common::Keyframe b = Render("S01-A-P20", 2.1, {2, 5});
  fs::create_directories(dir_ / "d1");
  fs::create_directories(dir_ / "d2");
  ASSERT_TRUE(common::WriteKeyframeFile(a, (dir_ / "d1" / common::KeyframeFileName(a.id)).string()).ok());
  ASSERT_TRUE(common::WriteKeyframeFile(b, (dir_ / "d2" / common::KeyframeFileName(b.id)).string()).ok());
  const std::string events = (dir_ / "events.jsonl").string();
  std::ofstream(events)
      << "{\"t\": 0.1, \"event\": \"node_connected\", \"node\": 1}\n"
      << "{\"t\": 5.2, \"event\": \"merge\", \"node_a\": 1, \"node_b\": 2, \"weight\": 130, "
         "\"pairs\": [{\"a\": \"1:9\", \"b\": \"2:9\", \"matches\": 20, \"inliers\": 15}, "
         "{\"a\": \"1:3\", \"b\": \"2:5\", \"matches\": 80, \"inliers\": 60}]}\n";
  auto pairs = ReadMergePairs(events);
  ASSERT_TRUE(pairs.ok()) << pairs.message();
  ASSERT_EQ(pairs->size(), 2u);
  EXPECT_EQ((*pairs)[0].a, (common::KeyframeId{1, 3}));  // most inliers first
  EXPECT_EQ((*pairs)[0].b, (common::KeyframeId{2, 5}));
  EXPECT_EQ((*pairs)[0].inliers, 60);
  std::string err;
  const std::string out = (dir_ / "merge").string();
  ASSERT_EQ(Inspect("--merge " + events + " --keyframes " + (dir_ / "d1").string() + "," +
                        (dir_ / "d2").string() + " --out " + out,
                    &err),
            0)
      << err;
  EXPECT_TRUE(fs::exists(out + "/merge_pair.png"));
  EXPECT_TRUE(fs::exists(out + "/keyframe_1_3.png"));
  EXPECT_TRUE(fs::exists(out + "/keyframe_2_5.png"));
  EXPECT_FALSE(ReadMergePairs(events, 1).ok());
}

TEST_F(InspectTest, TruncatedMissingAndForeignFilesAreRefusedClearly) {
  const common::Keyframe kf = Render("S01-A-0", 2.0, {1, 1});
  const std::string file = (dir_ / "kf.dkf").string();
  ASSERT_TRUE(common::WriteKeyframeFile(kf, file).ok());
  const auto size = fs::file_size(file);
  for (uintmax_t keep : {size - 1, size / 2, uintmax_t{20}, uintmax_t{5}}) {
    const std::string cut = (dir_ / "cut.dkf").string();
    fs::copy_file(file, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, keep);
    auto r = common::ReadKeyframeFile(cut);
    ASSERT_FALSE(r.ok()) << keep;
    EXPECT_NE(r.message().find("truncated"), std::string::npos) << r.message();
  }
  std::ofstream(dir_ / "foreign.dkf") << "P5 640 480 255 this is not a keyframe";
  auto foreign = common::ReadKeyframeFile((dir_ / "foreign.dkf").string());
  ASSERT_FALSE(foreign.ok());
  EXPECT_NE(foreign.message().find("not a dslam keyframe file"), std::string::npos);
  auto missing = common::ReadKeyframeFile((dir_ / "missing.dkf").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos);

  std::string err;
  fs::resize_file(file, size / 2);
  EXPECT_EQ(Inspect("--keyframe " + file + " --out " + (dir_ / "x.png").string(), &err), 1);
  EXPECT_NE(err.find("truncated keyframe file"), std::string::npos) << err;
  EXPECT_EQ(Inspect("--keyframe " + (dir_ / "missing.dkf").string() + " --out x.png", &err), 1);
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "x.png"));
}

}  // namespace
}  // namespace dslam::tools
