// The synthetic table scene: a 1.5 m x 1.0 m wooden table top (z = 0, centred at the world
// origin, z up) with a few dozen boxes and blocks of varied size, a textured floor 0.75 m
// below, one point light whose Lambert shading is baked into the textures.
// Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/core/status.h"
#include "render/texture.h"

namespace dslam::tools {

// A textured rectangle: point(a, b) = origin + a * edge_u + b * edge_v, a, b in [0, 1];
// edge_u x edge_v is the outward normal. Texel (0,0) sits at origin.
struct Surface {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d edge_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d edge_v = Eigen::Vector3d::UnitY();
  int texture = 0;
  Eigen::Vector3d Normal() const { return edge_u.cross(edge_v).normalized(); }
};

// A tile of a surface, what the rasteriser draws. Corners in order (0,0) (1,0) (1,1) (0,1).
struct Quad {
  Eigen::Vector3d corners[4];
  Eigen::Vector2d texel_uv[4];
  Eigen::Vector3d normal;
  int texture = 0;
};

// An upright box standing on the table: base centre (x, y, 0), size along its own axes,
// rotated by yaw about the world z axis.
struct Box {
  Eigen::Vector2d centre_xy = Eigen::Vector2d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Constant(0.1);
  double yaw_rad = 0.0;
};

struct SceneOptions {
  uint32_t seed = 1;
  int num_boxes = 36;
  double table_size_x_m = 1.5;
  double table_size_y_m = 1.0;
  double table_thickness_m = 0.04;
  double floor_z_m = -0.75;
  double floor_half_size_m = 3.0;
  double max_box_height_m = 0.14;
  // Texel spacing of the table and boxes (the floor uses 4x that).
  double texel_m = 0.001;
  // Optional folder of photographs used instead of procedural textures.
  std::string texture_dir;

  common::Status Check() const;
};

struct Scene {
  SceneOptions options;
  std::vector<Box> boxes;
  std::vector<Texture> textures;
  std::vector<Surface> surfaces;
  std::vector<Quad> quads;
  Eigen::Vector3d light_in_world = Eigen::Vector3d(0.4, -0.3, 1.8);
};

common::Result<Scene> BuildScene(const SceneOptions& options);

// Splits a surface into tiles no larger than tile_m on a side.
void AppendQuads(const Surface& surface, const Texture& texture, double tile_m,
                 std::vector<Quad>* quads);

}  // namespace dslam::tools
