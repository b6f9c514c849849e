// relative_poses.json and README.md of a rendered sequence.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "render/dataset_writer.h"
#include "render/overlap.h"

namespace dslam::tools {
namespace {

std::string PoseJson(const common::Rigid3d& pose) {
  char buffer[256];
  const Eigen::Quaterniond& q = pose.rotation;
  std::snprintf(buffer, sizeof(buffer),
                "{\"t\": [%.9f, %.9f, %.9f], \"q_xyzw\": [%.9f, %.9f, %.9f, %.9f]}",
                pose.translation.x(), pose.translation.y(), pose.translation.z(), q.x(), q.y(),
                q.z(), q.w());
  return buffer;
}

}  // namespace

common::Status WriteRelativePoses(const DatasetOptions& options, const std::string& path) {
  const auto found = FindSequence(options.sequence);
  if (!found.ok()) return found.status();
  const SequenceSpec& self = found.value();
  const common::PinholeCamera camera = DefaultCamera(options.width, options.height);
  OverlapOptions full;
  OverlapOptions rendered;
  rendered.duration_s = (options.NumFrames() - 1) / options.fps;
  rendered.step_s = std::min(rendered.step_s, std::max(rendered.duration_s, 1e-3));
  const auto self_full = SeenTableCells(self, camera, full);
  const auto self_rendered = SeenTableCells(self, camera, rendered);
  const common::Rigid3d world_from_self = WorldFromCam(self, 0.0);

  std::ostringstream json;
  json << "{\n  \"world_frame\": \"table top plane z = 0, origin at the table centre, x along "
          "the 1.5 m side, y along the 1.0 m side, z up; metres\",\n"
       << "  \"pose_convention\": \"world_from_cam (camera-to-world), camera x right, y down, "
          "z forward; q = (x, y, z, w)\",\n"
       << "  \"relative_convention\": \"this_first_from_other_first maps points from the other "
          "sequence's first camera frame into this sequence's first camera frame\",\n"
       << "  \"overlap_definition\": \"fraction of the 1 cm table-top cells seen by one "
          "sequence that the other also sees (occlusion ignored)\",\n"
       << "  \"seed\": " << options.seed << ",\n  \"sequence\": \"" << self.name << "\",\n"
       << "  \"first_pose\": " << PoseJson(world_from_self) << ",\n  \"others\": [\n";
  const auto& all = Sequences();
  for (size_t i = 0; i < all.size(); ++i) {
    const SequenceSpec& other = all[i];
    const common::Rigid3d world_from_other = WorldFromCam(other, 0.0);
    const auto other_full = SeenTableCells(other, camera, full);
    const auto other_rendered = SeenTableCells(other, camera, rendered);
    json << "    {\"sequence\": \"" << other.name << "\", \"first_pose\": "
         << PoseJson(world_from_other) << ",\n     \"this_first_from_other_first\": "
         << PoseJson(world_from_self.Inverse() * world_from_other)
         << ",\n     \"overlap_full_path\": {\"this_in_other\": "
         << OverlapFraction(self_full, other_full)
         << ", \"other_in_this\": " << OverlapFraction(other_full, self_full) << "}"
         << ",\n     \"overlap_rendered_duration\": {\"this_in_other\": "
         << OverlapFraction(self_rendered, other_rendered)
         << ", \"other_in_this\": " << OverlapFraction(other_rendered, self_rendered) << "}}"
         << (i + 1 < all.size() ? ",\n" : "\n");
    if (other.name != self.name && options.progress) {
      std::printf("overlap %s in %s: %.1f%% (full %.0f s paths), %.1f%% (first %.1f s)\n",
                  self.name.c_str(), other.name.c_str(),
                  100.0 * OverlapFraction(self_full, other_full), full.duration_s,
                  100.0 * OverlapFraction(self_rendered, other_rendered), rendered.duration_s);
    }
  }
  json << "  ]\n}\n";
  std::ofstream out(path);
  out << json.str();
  out.close();
  if (!out) return common::Status::Error("cannot write " + path);
  return common::Status::Ok();
}

common::Status WriteReadme(const DatasetOptions& options, const std::string& path) {
  std::ofstream out(path);
  out << "# " << options.sequence << " (synthetic, dslam-render, seed " << options.seed
      << ")\n\n"
      << "Rendered table scene in the TUM RGB-D layout; see docs/dataset.md of the dslam "
         "project.\n\n"
      << "- `rgb.txt`: `timestamp rgb/NNNNNN.png`, " << options.NumFrames() << " frames at "
      << options.fps << " Hz, timestamps in seconds from 0.\n"
      << "- `rgb/NNNNNN.png`: 8-bit grey, " << options.width << "x" << options.height
      << ", noise sigma " << options.sensor.noise_sigma << " grey levels"
      << (options.blur ? ", motion blur" : "")
      << (options.sensor.exposure_drift ? ", exposure drift" : "")
      << (options.sensor.vignetting ? ", vignetting" : "") << ".\n"
      << "- `groundtruth.txt`: TUM `timestamp tx ty tz qx qy qz qw`, camera-to-world "
         "(world_from_cam), metres, one pose per frame, exact.\n"
      << "- `camera.yaml`: OpenCV YAML intrinsics (pinhole, no distortion).\n"
      << (options.depth ? "- `depth.txt`, `depth/NNNNNN.png`: ground-truth depth (z along "
                          "the optical axis at the pixel centre), 16-bit PNG, value = "
                          "depth_m * 5000, 0 = no surface.\n"
                        : "")
      << "- `relative_poses.json`: world frame, first pose of every sequence of this seed, "
         "true relative transforms between first frames, overlap fractions.\n\n"
      << "World frame: table top z = 0, origin at its centre, x along the 1.5 m side, y "
         "along the 1.0 m side, z up. Camera: x right, y down, z forward.\n";
  out.close();
  if (!out) return common::Status::Error("cannot write " + path);
  return common::Status::Ok();
}

}  // namespace dslam::tools
