// A replay of a rendered TUM folder with a stretch cut out: [0, cut_from) s, then `black`
// black frames (a covered lens) at `fps` from cut_from on, then [resume_at, end) s. The
// images are linked, not copied; ground truth and camera.yaml are copied beside. Times are
// relative to the sequence's first frame.
#pragma once

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace dslam::testing {

inline std::string GapSequence(const std::string& src, const std::string& dst, double cut_from_s,
                               int black, double fps, double resume_at_s) {
  namespace fs = std::filesystem;
  EXPECT_LE(cut_from_s + black / fps, resume_at_s + 1e-9) << "black frames would overlap the resumed ones";
  std::error_code ec;
  fs::remove_all(dst, ec);
  fs::create_directories(dst + "/black");
  fs::create_directory_symlink(fs::absolute(src + "/rgb"), dst + "/rgb");
  fs::copy_file(src + "/camera.yaml", dst + "/camera.yaml");
  fs::copy_file(src + "/groundtruth.txt", dst + "/groundtruth.txt");
  const cv::Mat first = cv::imread(src + "/rgb/000000.png", cv::IMREAD_GRAYSCALE);
  cv::imwrite(dst + "/black/black.png", cv::Mat::zeros(first.empty() ? 480 : first.rows,
                                                       first.empty() ? 640 : first.cols, CV_8UC1));
  std::ifstream in(src + "/rgb.txt");
  std::ofstream out(dst + "/rgb.txt");
  std::string line;
  bool have_clock = false, gap_written = false;
  double clock = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      out << line << "\n";
      continue;
    }
    if (!have_clock) clock = std::stod(line), have_clock = true;
    const double t = std::stod(line) - clock;
    if (t >= cut_from_s && !gap_written) {
      for (int i = 0; i < black; ++i)
        out << std::fixed << std::setprecision(6) << clock + cut_from_s + i / fps << " black/black.png\n";
      gap_written = true;
    }
    if (t < cut_from_s || t >= resume_at_s) out << line << "\n";
  }
  return dst;
}

}  // namespace dslam::testing
