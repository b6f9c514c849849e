// dslam-render: renders the synthetic multi-agent dataset (DIST-Mono-like table scene).
#include <cstdio>
#include <iostream>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "render/board.h"
#include "render/dataset_writer.h"
#include "render/overlap.h"

int main(int argc, char** argv) {
  using dslam::tools::DatasetOptions;
  dslam::common::InitLogging(argv[0]);
  DatasetOptions options;
  int seed = 1;
  bool full = false, overlap_table = false, quiet = false;
  int board_views = 0;
  dslam::common::FlagParser flags(
      "dslam-render",
      "Renders a synthetic sequence of the table scene (TUM layout). Sequences: S01-A-0, "
      "S01-A-P20, S01-B-0, S01-B-N20, S01-C-0; harder motion for tracking: S01-A-PAN (path A "
      "with fast pans, up to ~5 deg per 30 fps frame), S01-B-HAND (path B with hand shake; "
      "add --blur), S01-D-TURN (driving through a half turn above the table, 0.6 deg a frame).");
  flags.Add("sequence", &options.sequence, "sequence name");
  flags.Add("out", &options.out_dir, "output folder (created)");
  flags.Add("seconds", &options.seconds, "length in seconds");
  flags.Add("fps", &options.fps, "frames per second");
  flags.Add("seed", &seed, "scene seed (same seed = same scene, all sequences)");
  flags.Add("noise", &options.sensor.noise_sigma, "Gaussian noise sigma, grey levels");
  flags.AddSwitch("blur", &options.blur, "motion blur (5 sub-frames over 80% of a period)");
  flags.AddSwitch("exposure-drift", &options.sensor.exposure_drift, "slow exposure drift");
  flags.AddSwitch("vignetting", &options.sensor.vignetting, "radial vignetting");
  flags.AddSwitch("depth", &options.depth, "also write depth/ (16-bit PNG, 5000 per metre)");
  flags.Add("width", &options.width, "image width (fx scales with it)");
  flags.Add("height", &options.height, "image height");
  flags.Add("texture-dir", &options.texture_dir, "folder of photos used as textures");
  flags.AddSwitch("full", &full, "the seed's length: 240 s at 60 Hz");
  flags.AddSwitch("overlap-table", &overlap_table, "print the overlap table and exit");
  flags.AddSwitch("quiet", &quiet, "no progress line and no overlap lines");
  flags.Add("board-views", &board_views,
            "instead of a sequence: N chessboard views (PNG) and their true camera.yaml, for "
            "dslam-calibrate (docs/calibration.md)");
  const auto status = flags.Parse(argc, argv);
  if (!status.ok()) {
    std::cerr << "dslam-render: " << status.message() << "\n" << flags.Help();
    return 2;
  }
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (seed < 0) {
    std::cerr << "dslam-render: --seed must be >= 0\n";
    return 2;
  }
  options.seed = static_cast<uint32_t>(seed);
  options.progress = !quiet;
  if (overlap_table) {
    dslam::tools::OverlapOptions overlap;
    std::cout << "Full paths (" << overlap.duration_s << " s):\n"
              << dslam::tools::FormatOverlapTable(dslam::tools::OverlapTable(
                     dslam::tools::DefaultCamera(options.width, options.height), overlap));
    return 0;
  }
  if (flags.WasSet("board-views")) {
    dslam::tools::BoardViewsOptions board;
    board.out_dir = options.out_dir;
    board.views = board_views;
    board.width = options.width;
    board.height = options.height;
    board.seed = options.seed;
    if (flags.WasSet("noise")) board.noise_sigma = options.sensor.noise_sigma;
    const auto camera = dslam::tools::WriteBoardViews(board);
    if (!camera.ok()) {
      std::cerr << "dslam-render: " << camera.message() << "\n";
      return 1;
    }
    std::printf("%d board views %dx%d (%dx%d inner corners, %.3f m squares) and camera.yaml in "
                "%s; true camera %s\n",
                board.views, board.width, board.height, board.board.cols, board.board.rows,
                board.board.square_m, board.out_dir.c_str(), camera->ToString().c_str());
    return 0;
  }
  if (full) {
    if (!flags.WasSet("seconds")) options.seconds = dslam::tools::kFullDurationS;
    if (!flags.WasSet("fps")) options.fps = dslam::tools::kFullFps;
  }
  const auto stats = dslam::tools::WriteDataset(options);
  if (!stats.ok()) {
    std::cerr << "dslam-render: " << stats.message() << "\n";
    return 1;
  }
  std::printf("%s: %d frames %dx%d in %s; rendering %.1f frames/s (one thread), %.1f frames/s "
              "including PNG encoding and scene set-up\n",
              options.sequence.c_str(), stats->frames, options.width, options.height,
              options.out_dir.c_str(), stats->frames / std::max(stats->render_seconds, 1e-9),
              stats->frames / std::max(stats->total_seconds, 1e-9));
  return 0;
}
