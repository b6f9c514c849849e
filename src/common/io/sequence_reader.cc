#include "common/io/sequence_reader.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/io/trajectory_io.h"

namespace fs = std::filesystem;

namespace dslam::common {
namespace {

struct ImageEntry {
  double timestamp_s;
  std::string path;
  int index = 0;  // position in the sequence after --first (kept under --stride)
};

cv::Mat ToGrey(const cv::Mat& image) {
  if (image.channels() == 1 && image.depth() == CV_8U) return image;
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  if (grey.depth() == CV_16U) grey.convertTo(grey, CV_8U, 1.0 / 256.0);
  return grey;
}

// Images listed up front (TUM, EuRoC, KITTI, folder).
class ImageListReader : public SequenceReader {
 public:
  ImageListReader(std::vector<ImageEntry> entries, cv::Size size)
      : entries_(std::move(entries)), size_(size) {}

  Result<std::optional<Frame>> Next() override {
    if (next_ >= entries_.size()) return std::optional<Frame>();
    const ImageEntry& e = entries_[next_];
    cv::Mat image = cv::imread(e.path, cv::IMREAD_UNCHANGED);
    if (image.empty()) return Status::Error("cannot read image " + e.path);
    image = ToGrey(image);
    if (image.size() != size_)
      return Status::Error("image " + e.path + " has a different size than the first frame");
    ++next_;
    Frame f;
    f.index = e.index;
    f.timestamp_s = e.timestamp_s;
    f.image = image;
    return std::optional<Frame>(std::move(f));
  }
  int size() const override { return static_cast<int>(entries_.size()); }
  cv::Size image_size() const override { return size_; }

 private:
  std::vector<ImageEntry> entries_;
  cv::Size size_;
  size_t next_ = 0;
};

class VideoReader : public SequenceReader {
 public:
  VideoReader(cv::VideoCapture capture, int first, int last, int stride, cv::Size size, double fps)
      : capture_(std::move(capture)), first_(first), last_(last), stride_(stride), size_(size),
        fps_(fps) {}

  Result<std::optional<Frame>> Next() override {
    cv::Mat image;
    // Skip to --first, then to the next multiple of --stride after it.
    while (index_ < first_ || (index_ - first_) % stride_ != 0) {
      if (last_ >= 0 && index_ > last_) return std::optional<Frame>();
      if (!capture_.read(image)) return std::optional<Frame>();
      ++index_;
    }
    if (last_ >= 0 && index_ > last_) return std::optional<Frame>();
    if (!capture_.read(image) || image.empty()) return std::optional<Frame>();
    Frame f;
    f.index = index_ - first_;
    const double pos_ms = capture_.get(cv::CAP_PROP_POS_MSEC);
    f.timestamp_s = pos_ms > 0 ? pos_ms * 1e-3 : index_ / fps_;
    f.image = ToGrey(image);
    ++index_;
    return std::optional<Frame>(std::move(f));
  }
  int size() const override { return -1; }
  cv::Size image_size() const override { return size_; }

 private:
  cv::VideoCapture capture_;
  int first_, last_, stride_;
  cv::Size size_;
  double fps_;
  int index_ = 0;
};

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp" ||
         ext == ".tif" || ext == ".tiff" || ext == ".ppm";
}

Result<std::vector<ImageEntry>> ListTum(const fs::path& dir) {
  const fs::path list = dir / "rgb.txt";
  std::ifstream in(list);
  if (!in) return Status::Error("TUM sequence: cannot open " + list.string());
  std::vector<ImageEntry> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t;
    std::string file;
    if (!(s >> t >> file))
      return Status::Error(list.string() + ":" + std::to_string(line_no) + ": expected 'time file'");
    out.push_back({t, (dir / file).string()});
  }
  return out;
}

Result<std::vector<ImageEntry>> ListEuroc(const fs::path& dir) {
  fs::path cam = dir / "mav0" / "cam0";
  if (!fs::exists(cam)) cam = dir / "cam0";
  if (!fs::exists(cam)) cam = dir;
  const fs::path csv = cam / "data.csv";
  std::ifstream in(csv);
  if (!in) return Status::Error("EuRoC sequence: cannot open " + csv.string());
  std::vector<ImageEntry> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos)
      return Status::Error(csv.string() + ":" + std::to_string(line_no) + ": expected 'ns,file'");
    std::string file = line.substr(comma + 1);
    while (!file.empty() && (file.back() == '\r' || file.back() == ' ')) file.pop_back();
    const double t_ns = std::strtod(line.substr(0, comma).c_str(), nullptr);
    out.push_back({t_ns * 1e-9, (cam / "data" / file).string()});
  }
  return out;
}

std::vector<fs::path> SortedImages(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && IsImageFile(e.path())) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

Result<std::vector<ImageEntry>> ListKitti(const fs::path& dir) {
  const fs::path images = dir / "image_0";
  if (!fs::is_directory(images))
    return Status::Error("KITTI sequence: no image_0/ folder in " + dir.string());
  auto times = ReadTimes((dir / "times.txt").string());
  if (!times.ok()) return times.status().WithContext("KITTI sequence");
  const auto files = SortedImages(images);
  if (files.size() != times->size())
    return Status::Error("KITTI sequence: " + std::to_string(files.size()) + " images but " +
                         std::to_string(times->size()) + " timestamps in times.txt");
  std::vector<ImageEntry> out;
  for (size_t i = 0; i < files.size(); ++i) out.push_back({(*times)[i], files[i].string()});
  return out;
}

Result<std::vector<ImageEntry>> ListFolder(const fs::path& dir, double fps) {
  std::vector<ImageEntry> out;
  const auto files = SortedImages(dir);
  for (size_t i = 0; i < files.size(); ++i) out.push_back({i / fps, files[i].string()});
  return out;
}

}  // namespace

Result<std::unique_ptr<SequenceReader>> OpenSequence(const SequenceOptions& o) {
  if (o.first < 0) return Status::Error("--first must be >= 0");
  if (o.last >= 0 && o.last < o.first) return Status::Error("--last is before --first");
  if (o.stride < 1) return Status::Error("--stride must be >= 1");
  if (!fs::exists(o.path)) return Status::Error("dataset not found: " + o.path);

  if (o.format == "video") {
    cv::VideoCapture capture(o.path);
    if (!capture.isOpened()) return Status::Error("cannot open video " + o.path);
    const cv::Size size(static_cast<int>(capture.get(cv::CAP_PROP_FRAME_WIDTH)),
                        static_cast<int>(capture.get(cv::CAP_PROP_FRAME_HEIGHT)));
    double fps = capture.get(cv::CAP_PROP_FPS);
    if (!(fps > 0)) fps = 30.0;
    return std::unique_ptr<SequenceReader>(
        new VideoReader(std::move(capture), o.first, o.last, o.stride, size, fps));
  }

  if (!fs::is_directory(o.path)) return Status::Error("dataset is not a folder: " + o.path);
  Result<std::vector<ImageEntry>> entries = Status::Error("unknown format");
  if (o.format == "tum") entries = ListTum(o.path);
  else if (o.format == "euroc") entries = ListEuroc(o.path);
  else if (o.format == "kitti") entries = ListKitti(o.path);
  else if (o.format == "folder") entries = ListFolder(o.path, o.folder_fps);
  else
    return Status::Error("unknown dataset format '" + o.format +
                         "' (tum, euroc, kitti, folder, video)");
  if (!entries.ok()) return entries.status();

  std::vector<ImageEntry> list = std::move(*entries);
  if (o.last >= 0 && static_cast<size_t>(o.last) + 1 < list.size()) list.resize(o.last + 1);
  if (static_cast<size_t>(o.first) >= list.size())
    return Status::Error("dataset " + o.path + " has no frames in the requested range");
  list.erase(list.begin(), list.begin() + o.first);
  std::vector<ImageEntry> used;
  for (size_t i = 0; i < list.size(); i += static_cast<size_t>(o.stride)) {
    used.push_back(std::move(list[i]));
    used.back().index = static_cast<int>(i);
  }
  list = std::move(used);

  const cv::Mat first = cv::imread(list.front().path, cv::IMREAD_UNCHANGED);
  if (first.empty()) return Status::Error("cannot read image " + list.front().path);
  return std::unique_ptr<SequenceReader>(new ImageListReader(std::move(list), first.size()));
}

}  // namespace dslam::common
