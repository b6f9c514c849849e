#include "render/rasteriser.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>

namespace dslam::tools {
namespace {

constexpr float kBackground = 0.5f;

}  // namespace

Rasteriser::Rasteriser(const Scene* scene, const common::PinholeCamera& camera,
                       RenderOptions options)
    : scene_(scene), camera_(camera), options_(options) {
  CHECK(scene_ != nullptr);
  CHECK(!camera_.HasDistortion()) << "the rasteriser renders undistorted pinhole images";
  CHECK_GE(options_.supersampling, 1);
  const int s = options_.supersampling;
  ss_width_ = camera_.width * s;
  ss_height_ = camera_.height * s;
  // Pixel centres are integers at both resolutions: output pixel x covers [x-0.5, x+0.5].
  fx_ = camera_.fx * s;
  fy_ = camera_.fy * s;
  cx_ = (camera_.cx + 0.5) * s - 0.5;
  cy_ = (camera_.cy + 0.5) * s - 0.5;
  colour_.resize(static_cast<size_t>(ss_width_) * ss_height_);
  inv_depth_.resize(colour_.size());
}

RenderedFrame Rasteriser::Render(const common::Rigid3d& world_from_cam) {
  std::fill(colour_.begin(), colour_.end(), kBackground);
  std::fill(inv_depth_.begin(), inv_depth_.end(), 0.0f);
  const common::Rigid3d cam_from_world = world_from_cam.Inverse();
  for (const Quad& quad : scene_->quads) DrawQuad(quad, cam_from_world, world_from_cam.translation);
  RenderedFrame frame;
  Downsample(&frame);
  return frame;
}

void Rasteriser::DrawQuad(const Quad& quad, const common::Rigid3d& cam_from_world,
                          const Eigen::Vector3d& cam_centre_in_world) {
  // Back faces: every surface is one side of a closed solid or faces up.
  if (quad.normal.dot(cam_centre_in_world - quad.corners[0]) <= 0.0) return;
  Vertex in[4];
  int behind = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d p = cam_from_world * quad.corners[k];
    in[k] = {p.x(), p.y(), p.z(), quad.texel_uv[k].x(), quad.texel_uv[k].y()};
    if (p.z() < options_.near_m) ++behind;
  }
  if (behind == 4) return;
  // Clip the polygon against z >= near (Sutherland-Hodgman, one plane).
  Vertex poly[8];
  int n = 0;
  const double near = options_.near_m;
  for (int k = 0; k < 4; ++k) {
    const Vertex& a = in[k];
    const Vertex& b = in[(k + 1) % 4];
    const bool a_in = a.z >= near, b_in = b.z >= near;
    if (a_in) poly[n++] = a;
    if (a_in != b_in) {
      const double t = (near - a.z) / (b.z - a.z);
      poly[n++] = {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), near, a.u + t * (b.u - a.u),
                   a.v + t * (b.v - a.v)};
    }
  }
  // Cheap frustum test on the clipped polygon's projection.
  double min_x = 1e30, max_x = -1e30, min_y = 1e30, max_y = -1e30;
  for (int k = 0; k < n; ++k) {
    const double sx = fx_ * poly[k].x / poly[k].z + cx_;
    const double sy = fy_ * poly[k].y / poly[k].z + cy_;
    min_x = std::min(min_x, sx), max_x = std::max(max_x, sx);
    min_y = std::min(min_y, sy), max_y = std::max(max_y, sy);
  }
  if (max_x < 0 || max_y < 0 || min_x > ss_width_ - 1 || min_y > ss_height_ - 1) return;
  const Texture& texture = scene_->textures[quad.texture];
  for (int k = 1; k + 1 < n; ++k) DrawTriangle(poly[0], poly[k], poly[k + 1], texture);
}

void Rasteriser::DrawTriangle(const Vertex& a, const Vertex& b, const Vertex& c,
                              const Texture& texture) {
  struct Screen {
    double x, y, iz, uz, vz;
  };
  auto to_screen = [&](const Vertex& v) {
    const double iz = 1.0 / v.z;
    return Screen{fx_ * v.x * iz + cx_, fy_ * v.y * iz + cy_, iz, v.u * iz, v.v * iz};
  };
  Screen p[3] = {to_screen(a), to_screen(b), to_screen(c)};
  double det = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y);
  if (std::abs(det) < 1e-12) return;
  if (det < 0) {
    std::swap(p[1], p[2]);
    det = -det;
  }
  const double d1x = p[1].x - p[0].x, d1y = p[1].y - p[0].y;
  const double d2x = p[2].x - p[0].x, d2y = p[2].y - p[0].y;
  // Screen-space linear attributes A(x, y) = A0 + ddx * (x - x0) + ddy * (y - y0).
  auto gradient = [&](double a0, double a1, double a2, double* ddx, double* ddy) {
    *ddx = ((a1 - a0) * d2y - (a2 - a0) * d1y) / det;
    *ddy = ((a2 - a0) * d1x - (a1 - a0) * d2x) / det;
  };
  double iz_dx, iz_dy, uz_dx, uz_dy, vz_dx, vz_dy;
  gradient(p[0].iz, p[1].iz, p[2].iz, &iz_dx, &iz_dy);
  gradient(p[0].uz, p[1].uz, p[2].uz, &uz_dx, &uz_dy);
  gradient(p[0].vz, p[1].vz, p[2].vz, &vz_dx, &vz_dy);

  const int y_begin = std::max(0, static_cast<int>(std::ceil(std::min({p[0].y, p[1].y, p[2].y}))));
  const int y_end =
      std::min(ss_height_ - 1, static_cast<int>(std::floor(std::max({p[0].y, p[1].y, p[2].y}))));
  const int x_min = std::max(0, static_cast<int>(std::ceil(std::min({p[0].x, p[1].x, p[2].x}))));
  const int x_max =
      std::min(ss_width_ - 1, static_cast<int>(std::floor(std::max({p[0].x, p[1].x, p[2].x}))));
  constexpr double kEps = 1e-7;
  for (int y = y_begin; y <= y_end; ++y) {
    // Each edge (a -> b) is inside where (b.x-a.x)(y-a.y) - (b.y-a.y)(x-a.x) >= 0.
    double lo = x_min, hi = x_max;
    bool empty = false;
    for (int e = 0; e < 3 && !empty; ++e) {
      const Screen& ea = p[e];
      const Screen& eb = p[(e + 1) % 3];
      const double k = -(eb.y - ea.y);
      const double c0 = (eb.x - ea.x) * (y - ea.y) + (eb.y - ea.y) * ea.x;
      if (k > 0) {
        lo = std::max(lo, -c0 / k - kEps);
      } else if (k < 0) {
        hi = std::min(hi, -c0 / k + kEps);
      } else if (c0 < 0) {
        empty = true;
      }
    }
    if (empty) continue;
    const int xs = static_cast<int>(std::ceil(lo));
    const int xe = static_cast<int>(std::floor(hi));
    if (xs > xe) continue;
    const double dx0 = xs - p[0].x, dy0 = y - p[0].y;
    double iz = p[0].iz + iz_dx * dx0 + iz_dy * dy0;
    double uz = p[0].uz + uz_dx * dx0 + uz_dy * dy0;
    double vz = p[0].vz + vz_dx * dx0 + vz_dy * dy0;
    float* depth_row = inv_depth_.data() + static_cast<size_t>(y) * ss_width_;
    float* colour_row = colour_.data() + static_cast<size_t>(y) * ss_width_;
    for (int x = xs; x <= xe; ++x) {
      if (iz > depth_row[x]) {
        depth_row[x] = static_cast<float>(iz);
        const double z = 1.0 / iz;
        colour_row[x] = texture.Sample(static_cast<float>(uz * z), static_cast<float>(vz * z));
      }
      iz += iz_dx;
      uz += uz_dx;
      vz += vz_dx;
    }
  }
}

void Rasteriser::Downsample(RenderedFrame* frame) const {
  const int s = options_.supersampling;
  const float norm = 1.0f / static_cast<float>(s * s);
  frame->intensity.create(camera_.height, camera_.width, CV_32F);
  frame->depth_m.create(camera_.height, camera_.width, CV_32F);
  for (int y = 0; y < camera_.height; ++y) {
    auto* out = frame->intensity.ptr<float>(y);
    auto* depth = frame->depth_m.ptr<float>(y);
    for (int x = 0; x < camera_.width; ++x) {
      float sum = 0.f, inv_sum = 0.f, inv_min = 1e30f, inv_max = 0.f;
      int covered = 0;
      for (int j = 0; j < s; ++j) {
        const size_t row = static_cast<size_t>(y * s + j) * ss_width_ + x * s;
        for (int i = 0; i < s; ++i) {
          sum += colour_[row + i];
          const float iz = inv_depth_[row + i];
          if (iz > 0.f) {
            ++covered;
            inv_sum += iz;
            inv_min = std::min(inv_min, iz);
            inv_max = std::max(inv_max, iz);
          }
        }
      }
      out[x] = sum * norm;
      // On one plane inverse depth is linear on screen, so the mean over the symmetric
      // sample pattern is the inverse depth at the pixel centre. At depth edges (or a
      // partly empty pixel) the nearest sample wins.
      if (covered == 0) {
        depth[x] = 0.f;
      } else if (covered == s * s && inv_max < inv_min * 1.01f) {
        depth[x] = static_cast<float>(covered) / inv_sum;
      } else {
        depth[x] = 1.0f / inv_max;
      }
    }
  }
}

}  // namespace dslam::tools
