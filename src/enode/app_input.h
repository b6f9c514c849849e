// Where an enode run's frames come from (app.cc opens it once): a dataset replay, a V4L2
// camera (--camera) or a recorded sequence played like a camera (--camera-emulate).
#pragma once

#include <memory>
#include <string>

#include "common/core/status.h"
#include "common/io/live_source.h"
#include "enode/app.h"
#include "enode/tracking/lens_self_calibration.h"

namespace dslam::enode {

struct AppInput {
  std::unique_ptr<common::SequenceReader> reader;
  const common::LiveSource* live = nullptr;  // `reader`, when it is a live source
  std::string name;                          // for log lines: the device or the folder
};

common::Result<AppInput> OpenAppInput(const AppOptions& options);

// The folder a replay reads (--camera-emulate's, else --dataset's; empty for --camera).
const std::string& ReplayFolder(const AppOptions& options);

// The calibration file a dataset of `format` keeps in its own folder, if it is there:
// KITTI's calib.txt, EuRoC's mav0/cam0/sensor.yaml, camera.yaml for the others (what
// dslam-render and enode --record write). Empty when there is none.
std::string DatasetCalibration(const std::string& dataset, const std::string& format);

// The radial term the first frames of the replay show `camera` lacks (undistorted as the
// pipeline will; docs/enode.md, "Lens self-calibration"). The frames it reads are handed back:
// `source->reader` then delivers them first, then the rest. A frame that cannot be read
// ends the pass early; nothing is applied when the result says so.
LensSelfCalibrationResult CalibrateLens(const AppOptions& options, const common::PinholeCamera& camera,
                                        AppInput* source);

// "640x480" -> 640, 480.
common::Status ParseImageSize(const std::string& text, int* width, int* height);

}  // namespace dslam::enode
