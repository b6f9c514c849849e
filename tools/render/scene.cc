#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace dslam::tools {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kAmbient = 0.35;

int TexelCount(double length_m, double texel_m) {
  return std::max(2, static_cast<int>(std::lround(length_m / texel_m)) + 1);
}

// Multiplies every texel by ambient + Lambert term of the point light at its position.
void BakeLambert(const Surface& surface, const Eigen::Vector3d& light, Texture* texture) {
  const Eigen::Vector3d normal = surface.Normal();
  const int w = texture->width(), h = texture->height();
  const double ref_distance = light.z() + 0.2;
  for (int r = 0; r < h; ++r) {
    auto* row = texture->texels.ptr<float>(r);
    const double b = static_cast<double>(r) / (h - 1);
    for (int c = 0; c < w; ++c) {
      const double a = static_cast<double>(c) / (w - 1);
      const Eigen::Vector3d p = surface.origin + a * surface.edge_u + b * surface.edge_v;
      const Eigen::Vector3d to_light = light - p;
      const double d = to_light.norm();
      const double lambert = std::max(0.0, normal.dot(to_light) / d);
      const double falloff = std::min(1.5, (ref_distance * ref_distance) / (d * d));
      row[c] *= static_cast<float>(kAmbient + (1.0 - kAmbient) * lambert * falloff);
    }
  }
}

std::vector<Box> PlaceBoxes(const SceneOptions& o, std::mt19937* rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Box> boxes;
  std::vector<double> radii;
  for (int attempt = 0; attempt < 5000 && static_cast<int>(boxes.size()) < o.num_boxes;
       ++attempt) {
    Box box;
    const bool plank = unit(*rng) < 0.2;
    const double sx = plank ? 0.18 + 0.12 * unit(*rng) : 0.04 + 0.14 * unit(*rng);
    const double sy = plank ? 0.03 + 0.04 * unit(*rng) : sx * (0.5 + 0.7 * unit(*rng));
    const double sz = plank ? 0.02 + 0.04 * unit(*rng)
                            : 0.02 + (o.max_box_height_m - 0.02) * unit(*rng);
    box.size_m = Eigen::Vector3d(sx, sy, sz);
    box.yaw_rad = kPi * unit(*rng);
    const double radius = 0.5 * std::hypot(sx, sy);
    const double margin = radius + 0.02;
    const double half_x = 0.5 * o.table_size_x_m - margin;
    const double half_y = 0.5 * o.table_size_y_m - margin;
    if (half_x <= 0 || half_y <= 0) continue;
    box.centre_xy = Eigen::Vector2d((2 * unit(*rng) - 1) * half_x, (2 * unit(*rng) - 1) * half_y);
    bool free = true;
    for (size_t i = 0; i < boxes.size() && free; ++i) {
      free = (boxes[i].centre_xy - box.centre_xy).norm() > radii[i] + radius + 0.01;
    }
    if (!free) continue;
    boxes.push_back(box);
    radii.push_back(radius);
  }
  return boxes;
}

// Top and four sides of a box (the bottom is never seen), outward normals.
std::vector<Surface> BoxSurfaces(const Box& box) {
  const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
  const Eigen::Vector3d ax(c, s, 0), ay(-s, c, 0), up(0, 0, 1);
  const Eigen::Vector3d hx = 0.5 * box.size_m.x() * ax, hy = 0.5 * box.size_m.y() * ay;
  const Eigen::Vector3d h = box.size_m.z() * up;
  const Eigen::Vector3d base(box.centre_xy.x(), box.centre_xy.y(), 0.0);
  std::vector<Surface> out(5);
  out[0] = {base - hx - hy + h, 2 * hx, 2 * hy, 0};  // top, +z
  out[1] = {base - hx - hy, 2 * hx, h, 0};           // -ay
  out[2] = {base + hx + hy, -2 * hx, h, 0};          // +ay
  out[3] = {base + hx - hy, 2 * hy, h, 0};           // +ax
  out[4] = {base - hx + hy, -2 * hy, h, 0};          // -ax
  return out;
}

std::vector<Surface> TableSurfaces(const SceneOptions& o) {
  const double x = o.table_size_x_m, y = o.table_size_y_m, t = o.table_thickness_m;
  const Eigen::Vector3d ex(x, 0, 0), ey(0, y, 0), et(0, 0, t);
  std::vector<Surface> out(5);
  out[0] = {Eigen::Vector3d(-x / 2, -y / 2, 0), ex, ey, 0};         // top
  out[1] = {Eigen::Vector3d(-x / 2, -y / 2, -t), ex, et, 0};        // -y side
  out[2] = {Eigen::Vector3d(x / 2, y / 2, -t), -ex, et, 0};         // +y side
  out[3] = {Eigen::Vector3d(x / 2, -y / 2, -t), ey, et, 0};         // +x side
  out[4] = {Eigen::Vector3d(-x / 2, y / 2, -t), -ey, et, 0};        // -x side
  return out;
}

}  // namespace

common::Status SceneOptions::Check() const {
  if (num_boxes < 0 || num_boxes > 500) return common::Status::Error("num_boxes out of range");
  if (table_size_x_m <= 0.1 || table_size_y_m <= 0.1) {
    return common::Status::Error("table too small");
  }
  if (texel_m <= 0.0001 || texel_m > 0.02) return common::Status::Error("texel_m out of range");
  if (floor_z_m >= -table_thickness_m) return common::Status::Error("floor above the table");
  return common::Status::Ok();
}

void AppendQuads(const Surface& surface, const Texture& texture, double tile_m,
                 std::vector<Quad>* quads) {
  const int nu = std::max(1, static_cast<int>(std::ceil(surface.edge_u.norm() / tile_m)));
  const int nv = std::max(1, static_cast<int>(std::ceil(surface.edge_v.norm() / tile_m)));
  const double tu = texture.width() - 1, tv = texture.height() - 1;
  const Eigen::Vector3d normal = surface.Normal();
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const double a[4] = {double(i) / nu, double(i + 1) / nu, double(i + 1) / nu, double(i) / nu};
      const double b[4] = {double(j) / nv, double(j) / nv, double(j + 1) / nv, double(j + 1) / nv};
      Quad q;
      for (int k = 0; k < 4; ++k) {
        q.corners[k] = surface.origin + a[k] * surface.edge_u + b[k] * surface.edge_v;
        q.texel_uv[k] = Eigen::Vector2d(a[k] * tu, b[k] * tv);
      }
      q.normal = normal;
      q.texture = surface.texture;
      quads->push_back(q);
    }
  }
}

common::Result<Scene> BuildScene(const SceneOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  std::vector<Texture> photos;
  if (!options.texture_dir.empty()) {
    auto loaded = LoadTextureDir(options.texture_dir);
    if (!loaded.ok()) return loaded.status();
    photos = std::move(loaded).value();
  }
  Scene scene;
  scene.options = options;
  std::mt19937 rng(options.seed);
  scene.boxes = PlaceBoxes(options, &rng);

  struct Item {
    Surface surface;
    TextureStyle style;
    double texel_m;
    double tile_m;
  };
  std::vector<Item> items;
  const double floor = options.floor_z_m, half = options.floor_half_size_m;
  items.push_back({{Eigen::Vector3d(-half, -half, floor), Eigen::Vector3d(2 * half, 0, 0),
                    Eigen::Vector3d(0, 2 * half, 0), 0},
                   TextureStyle::kConcrete, 4 * options.texel_m, 0.5});
  for (const Surface& s : TableSurfaces(options)) {
    items.push_back({s, TextureStyle::kWood, options.texel_m, 0.25});
  }
  for (const Box& box : scene.boxes) {
    for (const Surface& s : BoxSurfaces(box)) {
      items.push_back({s, TextureStyle::kWood, options.texel_m, 0.25});
    }
  }
  for (Item& item : items) {
    const int w = TexelCount(item.surface.edge_u.norm(), item.texel_m);
    const int h = TexelCount(item.surface.edge_v.norm(), item.texel_m);
    Texture texture;
    if (!photos.empty()) {
      texture = FitPhoto(photos[rng() % photos.size()], w, h);
    } else {
      texture = MakeProceduralTexture(w, h, item.texel_m,
                                      ProceduralTextureParams::Random(item.style, &rng));
    }
    BakeLambert(item.surface, scene.light_in_world, &texture);
    item.surface.texture = static_cast<int>(scene.textures.size());
    scene.textures.push_back(std::move(texture));
    scene.surfaces.push_back(item.surface);
    AppendQuads(item.surface, scene.textures.back(), item.tile_m, &scene.quads);
  }
  return scene;
}

}  // namespace dslam::tools
