// Trajectories (camera-to-world poses with timestamps) and ground-truth files:
// TUM (timestamp tx ty tz qx qy qz qw), KITTI odometry poses (3x4 row-major, times from
// times.txt), EuRoC ground truth csv/txt (t[ns] x y z qw qx qy qz, w first; body frame).
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/geometry/rigid3.h"

namespace dslam::common {

struct StampedPose {
  double timestamp_s = 0.0;
  Rigid3d world_from_cam;
};
using Trajectory = std::vector<StampedPose>;

Result<Trajectory> ReadTumTrajectory(const std::string& path);
Status WriteTumTrajectory(const Trajectory& trajectory, const std::string& path);

// KITTI poses carry no time: `times_path` (times.txt) stamps them; empty = frame index.
Result<Trajectory> ReadKittiPoses(const std::string& path, const std::string& times_path);
// One timestamp per line, seconds (KITTI times.txt).
Result<std::vector<double>> ReadTimes(const std::string& path);

// EuRoC ground truth (data.csv of state_groundtruth_estimate0 or the txt variant): body
// poses. Apply the camera extrinsic (body_from_cam) to get camera poses.
Result<Trajectory> ReadEurocGroundTruth(const std::string& path,
                                        const Rigid3d& body_from_cam = Rigid3d());

// Reads by format name: "tum", "kitti", "euroc".
Result<Trajectory> ReadTrajectory(const std::string& path, const std::string& format,
                                  const std::string& times_path = "");

}  // namespace dslam::common
