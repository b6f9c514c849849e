// CPU rasteriser for the synthetic scene: box faces, table and floor tiles are clipped at
// the near plane, split into triangles and filled with a z-buffer (inverse depth) and
// perspective-correct bilinear texture lookups, on a supersampled grid that is averaged
// down to the output size (anti-aliasing). Single-threaded; one instance per thread.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "common/camera/pinhole_camera.h"
#include "common/geometry/rigid3.h"
#include "render/scene.h"

namespace dslam::tools {

struct RenderOptions {
  int supersampling = 2;  // samples per pixel along each axis
  double near_m = 0.01;
};

struct RenderedFrame {
  cv::Mat intensity;  // CV_32F, linear radiance in about [0, 1], before sensor effects
  cv::Mat depth_m;    // CV_32F, z in the camera frame at the pixel centre; 0 = no surface
};

class Rasteriser {
 public:
  // `scene` must outlive the rasteriser. The camera must have no distortion.
  Rasteriser(const Scene* scene, const common::PinholeCamera& camera,
             RenderOptions options = RenderOptions());

  RenderedFrame Render(const common::Rigid3d& world_from_cam);

 private:
  struct Vertex {
    double x, y, z;  // camera frame
    double u, v;     // texel coordinates
  };
  void DrawQuad(const Quad& quad, const common::Rigid3d& cam_from_world,
                const Eigen::Vector3d& cam_centre_in_world);
  void DrawTriangle(const Vertex& a, const Vertex& b, const Vertex& c, const Texture& texture);
  void Downsample(RenderedFrame* frame) const;

  const Scene* scene_;
  common::PinholeCamera camera_;
  RenderOptions options_;
  int ss_width_ = 0, ss_height_ = 0;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;  // of the supersampled grid
  std::vector<float> colour_;
  std::vector<float> inv_depth_;
};

}  // namespace dslam::tools
