// dslam-calibrate: the camera's intrinsics and distortion from views of a flat board, as the
// OpenCV YAML every --calib reads. See docs/calibration.md.
//   dslam-calibrate --images DIR --cols 9 --rows 6 --square 0.025 --out camera.yaml
//   dslam-calibrate --camera /dev/video0 [--camera-size 640x480] [--views 20] [--show] ...
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibrate/calibration.h"
#include "common/camera/calibration_io.h"
#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/io/sequence_reader.h"
#include "common/io/v4l2_camera.h"
#include "enode/viewer/x11_display.h"

namespace fs = std::filesystem;
using namespace dslam;

namespace {

constexpr const char* kWindow = "dslam-calibrate";
volatile std::sig_atomic_t g_interrupted = 0;  // set by SIGINT: stop collecting, calibrate

struct Options {
  std::string images, camera, camera_emulate, camera_size = "640x480";
  std::string board = "chessboard", out = "camera.yaml", detections, save_views, print_board;
  int views = 20;
  bool show = false;
};

int Fail(const std::string& message) {
  std::cerr << "dslam-calibrate: " << message << "\n";
  return 1;
}

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  for (const char* e : {".png", ".jpg", ".jpeg", ".pgm", ".bmp", ".tif", ".tiff", ".ppm"})
    if (ext == e) return true;
  return false;
}

common::Status WriteImage(const std::string& dir, const std::string& name, const cv::Mat& image) {
  const std::string path = (fs::path(dir) / name).string();
  if (!cv::imwrite(path, image)) return common::Status::Error("cannot write " + path);
  return common::Status::Ok();
}

// Every image file of the folder, sorted by name; a view for each one showing the board.
common::Result<std::vector<tools::BoardView>> FolderViews(const Options& o,
                                                          const tools::BoardSpec& board) {
  std::error_code ec;
  if (!fs::is_directory(o.images, ec)) return common::Status::Error("not a folder: " + o.images);
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(o.images, ec))
    if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) return common::Status::Error("no image files in " + o.images);
  std::vector<tools::BoardView> views;
  for (const fs::path& file : files) {
    const cv::Mat grey = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (grey.empty()) return common::Status::Error("cannot read image " + file.string());
    auto view = tools::DetectBoard(grey, board);
    if (view) {
      view->name = file.filename().string();
      views.push_back(*view);
    } else {
      std::cout << file.filename().string() << ": board not found\n";
    }
    if (!o.detections.empty())
      DSLAM_RETURN_IF_ERROR(WriteImage(o.detections, file.stem().string() + ".png",
                                       tools::DrawDetection(grey, board, view ? &*view : nullptr)));
  }
  std::cout << files.size() << " images in " << o.images << ", the board found in " << views.size()
            << "\n";
  return views;
}

// A live camera (or a folder played as one): a view each time the board, held still, differs
// enough from the views taken so far (tools::ViewSelector), until o.views or Ctrl-C / Esc.
common::Result<std::vector<tools::BoardView>> LiveViews(const Options& o,
                                                        const tools::BoardSpec& board) {
  std::unique_ptr<common::SequenceReader> reader;
  if (!o.camera.empty()) {
    common::V4l2Options v4l2;
    v4l2.device = o.camera;
    char end = 0;
    if (std::sscanf(o.camera_size.c_str(), "%dx%d%c", &v4l2.width, &v4l2.height, &end) != 2 ||
        v4l2.width <= 0 || v4l2.height <= 0)
      return common::Status::Error("--camera-size '" + o.camera_size +
                                   "': expected WIDTHxHEIGHT, e.g. 640x480");
    auto camera = common::V4l2Camera::Open(v4l2);
    if (!camera.ok()) return camera.status();
    reader = std::move(camera).value();
  } else {
    common::SequenceOptions folder;
    folder.format = "folder";
    folder.path = o.camera_emulate;
    auto opened = common::OpenSequence(folder);
    if (!opened.ok()) return opened.status();
    reader = std::move(opened).value();
  }
  bool show = o.show;
  std::unique_ptr<enode::XDisplayHold> display;
  if (show) {
    display = std::make_unique<enode::XDisplayHold>();
    if (!display->problem().empty()) {
      std::cout << "--show needs a display (" << display->problem()
                << "): carrying on without a window\n";
      show = false;
    }
  }
  std::signal(SIGINT, [](int) { g_interrupted = 1; });
  std::cout << "taking " << o.views
            << " views: hold the board still in a new place, distance "
               "or tilt for each; Ctrl-C"
            << (show ? " or Esc in the window" : "") << " stops early\n";
  tools::ViewSelector selector;
  int frames = 0;
  while (static_cast<int>(selector.taken().size()) < o.views && !g_interrupted) {
    auto frame = reader->Next();
    if (!frame.ok()) {
      if (g_interrupted) break;
      return frame.status();
    }
    if (!frame->has_value()) break;  // end of an emulated camera
    const cv::Mat& grey = (*frame)->image;
    ++frames;
    auto view = tools::DetectBoard(grey, board);
    if (view) {
      view->name = cv::format("view_%02d", static_cast<int>(selector.taken().size()));
      view->image = grey.clone();  // a camera may hand out its own buffer again
    }
    if (selector.Offer(view)) {
      std::cout << view->name << " taken (frame " << (*frame)->index << ")\n" << std::flush;
      if (!o.detections.empty())
        DSLAM_RETURN_IF_ERROR(WriteImage(o.detections, view->name + ".png",
                                         tools::DrawDetection(grey, board, &*view)));
      if (!o.save_views.empty())
        DSLAM_RETURN_IF_ERROR(WriteImage(o.save_views, view->name + ".png", grey));
    }
    if (show) {
      cv::Mat picture = tools::DrawDetection(grey, board, view ? &*view : nullptr);
      cv::putText(picture,
                  cv::format("%d/%d views", static_cast<int>(selector.taken().size()), o.views),
                  cv::Point(10, picture.rows - 15), cv::FONT_HERSHEY_SIMPLEX, 0.8,
                  cv::Scalar(255, 200, 0), 2);
      try {
        cv::imshow(kWindow, picture);
        const int key = cv::waitKey(1);
        if (key == 27 || key == 'q') break;
      } catch (const cv::Exception& e) {
        std::cout << "--show: no window (" << e.what() << "): carrying on without one\n";
        show = false;
      }
    }
  }
  std::signal(SIGINT, SIG_DFL);
  if (o.show && show) cv::destroyWindow(kWindow);
  std::cout << frames << " frames, " << selector.taken().size() << " views taken\n";
  return selector.taken();
}

}  // namespace

int main(int argc, char** argv) {
  common::InitLogging(argv[0]);
  Options o;
  tools::BoardSpec board;
  tools::CalibrationOptions calibration;
  std::string dictionary = board.dictionary;
  bool fit_k3 = false;
  common::FlagParser flags(
      "dslam-calibrate",
      "The camera's intrinsics and radial-tangential distortion (fx fy cx cy, k1 k2 p1 p2 k3)\n"
      "from views of a flat board, written as OpenCV YAML for --calib (docs/calibration.md).\n"
      "Input: --images DIR (every image file, sorted by name) or --camera /dev/videoN (a view\n"
      "each time the board, held still, differs enough from the views taken so far).\n"
      "Refuses (exit 1) fewer than --min-views views with the board found, views too similar\n"
      "to fix the focal length or the distortion (tilt strength below --min-tilt, corners over\n"
      "less than --min-coverage of the image), an RMS error above --max-rms and a focal length\n"
      "known to worse than 1%. Prints the RMS and per-view errors and the intrinsics.\n"
      "k3 is fitted only with --fit-k3 (written as 0 otherwise).\n"
      "Exit codes: 0 calibration written, 1 error or refused.");
  flags.Add("images", &o.images, "folder of board images");
  flags.Add("camera", &o.camera, "V4L2 device, e.g. /dev/video0 (live)");
  flags.Add("camera-size", &o.camera_size, "with --camera: WIDTHxHEIGHT asked of the driver");
  flags.Add("camera-emulate", &o.camera_emulate,
            "an image folder played as a live camera (tests; same view selection)");
  flags.Add("views", &o.views, "live: views to take");
  flags.AddSwitch("show", &o.show, "live: a window with the detections (needs a display)");
  flags.Add("board", &o.board,
            std::string("chessboard") + (tools::CharucoAvailable() ? " | charuco" : ""));
  flags.Add("cols", &board.cols, "inner corners per row (ChArUco: squares per row - 1)");
  flags.Add("rows", &board.rows, "inner corners per column (ChArUco: squares per column - 1)");
  flags.Add("square", &board.square_m, "side of a square, metres (measure the print)");
  flags.Add("marker", &board.marker_m, "ChArUco: side of a marker, metres (0 = 0.75 square)");
  flags.Add("dictionary", &dictionary, "ChArUco: OpenCV's marker dictionary");
  flags.Add("out", &o.out, "calibration file written (OpenCV YAML)");
  flags.Add("print-board", &o.print_board,
            "only write a printable picture of the board (PNG, 100 px per square) and exit");
  flags.Add("detections", &o.detections, "folder: every image with the detected corners (PNG)");
  flags.Add("save-views", &o.save_views, "live: folder for the views taken (PNG, for --images)");
  flags.Add("min-views", &calibration.min_views, "fewest views with the board found");
  flags.Add("max-rms", &calibration.max_rms_px, "largest RMS reprojection error accepted, px");
  flags.Add("min-tilt", &calibration.diversity.min_tilt, "least tilt strength of the views");
  flags.Add("min-coverage", &calibration.diversity.min_coverage,
            "least fraction of the image (8x6 cells) the corners cover");
  flags.AddSwitch("fit-k3", &fit_k3,
                  "fit k3 too (strong wide-angle lenses, views reaching the image corners); "
                  "default k3 = 0");
  const common::Status parsed = flags.Parse(argc, argv);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!parsed.ok()) return Fail(parsed.message() + "\n\n" + flags.Help());
  if (o.board == "chessboard") {
    board.type = tools::BoardType::kChessboard;
  } else if (o.board == "charuco") {
    board.type = tools::BoardType::kCharuco;
  } else {
    return Fail("unknown --board '" + o.board + "' (chessboard" +
                (tools::CharucoAvailable() ? ", charuco)" : "; charuco needs OpenCV's aruco)"));
  }
  board.dictionary = dictionary;
  calibration.fix_k3 = !fit_k3;
  if (auto s = board.Check(); !s.ok()) return Fail(s.message());
  if (auto s = calibration.Check(); !s.ok()) return Fail(s.message());
  if (!o.print_board.empty()) {
    if (!cv::imwrite(o.print_board, tools::DrawBoard(board, 100, 50)))
      return Fail("cannot write " + o.print_board);
    std::cout << "wrote " << o.print_board << ": print it flat and measure a square for --square\n";
    return 0;
  }
  const int inputs = !o.images.empty() + !o.camera.empty() + !o.camera_emulate.empty();
  if (inputs != 1) return Fail("give exactly one of --images DIR, --camera /dev/videoN");
  if (o.views < calibration.min_views)
    return Fail("--views " + std::to_string(o.views) + " is below --min-views " +
                std::to_string(calibration.min_views));
  if (!o.save_views.empty() && !o.images.empty()) return Fail("--save-views is for a live camera");
  if (o.out.empty()) return Fail("--out is required");
  for (const std::string& dir : {o.detections, o.save_views}) {
    std::error_code ec;
    if (!dir.empty()) fs::create_directories(dir, ec);
    if (ec) return Fail("cannot create " + dir + ": " + ec.message());
  }

  auto views = o.images.empty() ? LiveViews(o, board) : FolderViews(o, board);
  if (!views.ok()) return Fail(views.message());
  auto result = tools::Calibrate(*views, calibration);
  if (!result.ok()) return Fail(result.message());
  std::cout << tools::FormatReport(*result);
  if (auto s = tools::CheckQuality(*result, calibration); !s.ok())
    return Fail(s.message() + "; " + o.out + " not written");
  if (auto s = common::WriteOpenCvYaml(result->camera, o.out); !s.ok()) return Fail(s.message());
  std::cout << "wrote " << o.out << " (enode --calib " << o.out << ")\n";
  return 0;
}
