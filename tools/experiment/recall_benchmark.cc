#include "experiment/recall_benchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "common/concurrency/worker_pool.h"
#include "common/features/keyframe_match.h"
#include "render/paths.h"
#include "render/rasteriser.h"
#include "render/scene.h"
#include "render/sensor.h"

namespace dslam::tools {
namespace {

using common::Result;
using common::Rigid3d;
using common::Status;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDegToRad = M_PI / 180.0;
// Coarse depth kept per view for the disjointness test: one sample per kCoarseStep pixels.
constexpr int kCoarseStep = 4;
// A same-scene pair is disjoint only when no sample of either view projects within this
// margin of the other's image.
constexpr double kDisjointMarginPx = 16.0;
// Views closer than this to the table top could sit inside a box (boxes <= 0.14 m).
constexpr double kMinCameraHeightM = 0.17;
constexpr double kMaxTiltDeg = 75.0;  // second views: viewing direction from the vertical
// Close views per scene for disjoint pairs within a scene: 40 for 400 pairs and more.
int PoolViewsPerScene(int disjoint_pairs) { return std::clamp(disjoint_pairs / 10, 2, 40); }

// Camera rotation (columns x right, y down, z forward) with the given forward axis; the
// rotation about it is arbitrary (the caller adds a random roll).
Matrix3d BaseRotation(const Vector3d& forward) {
  const Vector3d h = std::abs(forward.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  const Vector3d y = (h - h.dot(forward) * forward).normalized();
  Matrix3d r;
  r.col(0) = y.cross(forward);
  r.col(1) = y;
  r.col(2) = forward;
  return r;
}

Matrix3d RollAboutOpticalAxis(double deg) {
  return Eigen::AngleAxisd(deg * kDegToRad, Vector3d::UnitZ()).toRotationMatrix();
}

// Unit vector from the table up towards the camera, `tilt_deg` from the vertical.
Vector3d UpDirection(double tilt_deg, double azimuth_deg) {
  const double t = tilt_deg * kDegToRad, a = azimuth_deg * kDegToRad;
  return {std::sin(t) * std::cos(a), std::sin(t) * std::sin(a), std::cos(t)};
}

RecallView MakeView(int scene, const Vector3d& target, const Matrix3d& world_r_cam,
                    double distance_m, double depth_scale) {
  RecallView v;
  v.scene = scene;
  v.target = target;
  v.distance_m = distance_m;
  v.depth_scale = depth_scale;
  v.world_from_cam =
      Rigid3d(Eigen::Quaterniond(world_r_cam), target - distance_m * world_r_cam.col(2));
  return v;
}

struct Sampler {
  std::mt19937 rng;
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  double LogUniform(double lo, double hi) { return std::exp(Uniform(std::log(lo), std::log(hi))); }
};

// A reference view: a table region seen from above, as the rendered sequences do.
RecallView SampleReference(int scene, Sampler* s) {
  const Vector3d target(s->Uniform(-0.45, 0.45), s->Uniform(-0.25, 0.25), 0.0);
  const Vector3d up = UpDirection(s->Uniform(0, 30), s->Uniform(0, 360));
  const Matrix3d r = BaseRotation(-up) * RollAboutOpticalAxis(s->Uniform(0, 360));
  return MakeView(scene, target, r, s->Uniform(0.45, 0.65), s->LogUniform(0.5, 2.0));
}

// A close view anywhere on the table, for disjoint pairs within one scene.
RecallView SamplePoolView(int scene, Sampler* s) {
  const Vector3d target(s->Uniform(-0.6, 0.6), s->Uniform(-0.38, 0.38), 0.0);
  const Vector3d up = UpDirection(s->Uniform(0, 20), s->Uniform(0, 360));
  const Matrix3d r = BaseRotation(-up) * RollAboutOpticalAxis(s->Uniform(0, 360));
  return MakeView(scene, target, r, s->Uniform(0.28, 0.4), s->LogUniform(0.5, 2.0));
}

// The second view of a shared pair: the reference's viewing direction turned by an angle
// in angle bin `angle_bin` about an axis perpendicular to it, the distance scaled by a ratio
// in ratio bin `ratio_bin`, a roll in [-180, 180) about the new optical axis, the target
// moved a little on the table.
RecallPair SampleSecond(const RecallView& ref, int angle_bin, int ratio_bin, Sampler* s,
                        RecallView* second) {
  const Matrix3d r1 = ref.world_from_cam.rotation.toRotationMatrix();
  const Vector3d up1 = -r1.col(2);
  RecallPair pair;
  for (int attempt = 0;; ++attempt) {
    CHECK(attempt < 10000) << "no second view fits the table";
    const double angle = s->Uniform(kRecallAngleEdgesDeg[angle_bin], kRecallAngleEdgesDeg[angle_bin + 1]);
    const double ratio = s->LogUniform(kRecallRatioEdges[ratio_bin], kRecallRatioEdges[ratio_bin + 1]);
    const double roll = s->Uniform(-180, 180);
    const double psi = s->Uniform(0, 360) * kDegToRad;
    const Vector3d axis = std::cos(psi) * r1.col(0) + std::sin(psi) * r1.col(1);
    const Matrix3d q = Eigen::AngleAxisd(angle * kDegToRad, axis).toRotationMatrix();
    const Vector3d up2 = q * up1;
    const double distance = ratio * ref.distance_m;
    if (std::acos(std::clamp(up2.z(), -1.0, 1.0)) > kMaxTiltDeg * kDegToRad) continue;
    if (distance * up2.z() < kMinCameraHeightM) continue;
    const double shift = s->Uniform(0, 0.35) * 0.6 * std::min(ref.distance_m, distance);
    const double phi = s->Uniform(0, 2 * M_PI);
    const Vector3d target = ref.target + shift * Vector3d(std::cos(phi), std::sin(phi), 0);
    *second = MakeView(ref.scene, target, q * r1 * RollAboutOpticalAxis(roll), distance,
                       s->LogUniform(0.5, 2.0));
    pair.angle_deg = angle;
    pair.roll_deg = std::abs(roll);
    pair.distance_ratio = ratio;
    return pair;
  }
}

// Fraction of x's sampled surface pixels that y sees: reprojected through x's depth, in
// front of y, inside y's image and in agreement with y's depth there (not occluded).
double SharedFraction(const cv::Mat& depth_x, const Rigid3d& world_from_x, const cv::Mat& depth_y,
                      const Rigid3d& world_from_y, const common::PinholeCamera& camera, int step) {
  const Rigid3d y_from_x = world_from_y.Inverse() * world_from_x;
  int valid = 0, shared = 0;
  for (int v = step / 2; v < depth_x.rows; v += step)
    for (int u = step / 2; u < depth_x.cols; u += step) {
      const float z = depth_x.at<float>(v, u);
      if (!(z > 0.f)) continue;
      ++valid;
      const Vector3d p = y_from_x * (z * camera.Unproject(Eigen::Vector2d(u, v)));
      if (p.z() < 0.01) continue;
      const Eigen::Vector2d q = camera.Project(p);
      const int ui = static_cast<int>(std::lround(q.x())), vi = static_cast<int>(std::lround(q.y()));
      if (ui < 0 || vi < 0 || ui >= depth_y.cols || vi >= depth_y.rows) continue;
      const float zy = depth_y.at<float>(vi, ui);
      if (zy > 0.f && std::abs(zy - p.z()) <= 0.02 * p.z()) ++shared;
    }
  return valid > 0 ? static_cast<double>(shared) / valid : 0.0;
}

cv::Mat CoarseDepth(const cv::Mat& depth) {
  cv::Mat coarse(depth.rows / kCoarseStep, depth.cols / kCoarseStep, CV_32FC1);
  for (int v = 0; v < coarse.rows; ++v)
    for (int u = 0; u < coarse.cols; ++u)
      coarse.at<float>(v, u) =
          depth.at<float>(v * kCoarseStep + kCoarseStep / 2, u * kCoarseStep + kCoarseStep / 2);
  return coarse;
}

// True when some sampled surface point of x lies in front of y and within the margin of
// y's image (occlusion ignored: a conservative "may share").
bool MayBeSeenBy(const cv::Mat& coarse_x, const Rigid3d& world_from_x, const Rigid3d& world_from_y,
                 const common::PinholeCamera& camera) {
  const Rigid3d y_from_x = world_from_y.Inverse() * world_from_x;
  for (int v = 0; v < coarse_x.rows; ++v)
    for (int u = 0; u < coarse_x.cols; ++u) {
      const float z = coarse_x.at<float>(v, u);
      if (!(z > 0.f)) continue;
      const Eigen::Vector2d px(u * kCoarseStep + kCoarseStep / 2, v * kCoarseStep + kCoarseStep / 2);
      const Vector3d p = y_from_x * (z * camera.Unproject(px));
      if (p.z() <= 0.0) continue;
      const Eigen::Vector2d q = camera.Project(p);
      if (q.x() > -kDisjointMarginPx && q.y() > -kDisjointMarginPx &&
          q.x() < camera.width + kDisjointMarginPx && q.y() < camera.height + kDisjointMarginPx)
        return true;
    }
  return false;
}

// The keyframe as the mnode receives it from an enode.
Result<common::KeyframePtr> MakeKeyframe(const RenderedFrame& frame, const RecallView& view,
                                         const common::PinholeCamera& camera, uint32_t noise_seed,
                                         const RecallBenchmarkOptions& o, size_t* wire_bytes) {
  common::Keyframe kf;
  kf.id = {1, noise_seed};
  kf.camera = camera;
  kf.map_from_kf = common::Sim3d(view.world_from_cam) *
                   common::Sim3d(Eigen::Quaterniond::Identity(), Vector3d::Zero(), view.depth_scale);
  SensorOptions sensor;
  sensor.noise_sigma = o.noise_sigma;
  sensor.seed = noise_seed;
  kf.image = ApplySensor(frame.intensity, 0.0, noise_seed, sensor);
  cv::Mat gx, gy, magnitude;
  cv::Sobel(kf.image, gx, CV_32F, 1, 0);  // 8 x the central-difference gradient
  cv::Sobel(kf.image, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  kf.inv_depth = cv::Mat::zeros(kf.image.size(), CV_32FC1);
  kf.variance = cv::Mat::zeros(kf.image.size(), CV_32FC1);
  const float min_sobel = static_cast<float>(8.0 * o.min_gradient);
  for (int v = 0; v < kf.image.rows; ++v)
    for (int u = 0; u < kf.image.cols; ++u) {
      const float z = frame.depth_m.at<float>(v, u);
      if (!(z > 0.f) || magnitude.at<float>(v, u) < min_sobel) continue;
      const double d = view.depth_scale / z;
      kf.inv_depth.at<float>(v, u) = static_cast<float>(d);
      kf.variance.at<float>(v, u) = static_cast<float>(std::pow(o.relative_depth_sigma * d, 2));
    }
  DSLAM_RETURN_IF_ERROR(common::ExtractKeyframeFeatures(o.features, &kf));
  common::Envelope envelope;
  envelope.sender = 1;
  envelope.sequence = 1;
  envelope.payload = std::move(kf);
  Result<std::string> bytes = common::Encode(envelope, o.codec);
  if (!bytes.ok()) return bytes.status();
  *wire_bytes = bytes->size();
  Result<common::Envelope> back = common::Decode(*bytes);
  if (!back.ok()) return back.status();
  auto* decoded = std::get_if<common::Keyframe>(&back->payload);
  if (decoded == nullptr) return Status::Error("decoded envelope holds no keyframe");
  // The overlap decision reads features and descriptors only; the pixels would hold
  // gigabytes over a benchmark.
  decoded->image.release();
  decoded->inv_depth.release();
  decoded->variance.release();
  return std::make_shared<const common::Keyframe>(std::move(*decoded));
}

// Runs the mnode's decision on one pair; a is node 1's database keyframe, b node 2's query.
void Decide(const common::Keyframe& a, const common::Keyframe& b, int index_a, int index_b,
            const mnode::OverlapDetectorOptions& options, RecallPair* pair) {
  auto ka = std::make_shared<common::Keyframe>(a);
  auto kb = std::make_shared<common::Keyframe>(b);
  ka->id = {1, static_cast<uint32_t>(index_a)};
  kb->id = {2, static_cast<uint32_t>(index_b)};
  mnode::OverlapDetector detector(options);
  CHECK(detector.Process(ka).ok());
  const Result<std::vector<mnode::DetectedOverlap>> found = detector.Process(kb);
  CHECK(found.ok()) << found.message();
  pair->detected = !found->empty();
  if (!pair->detected) return;
  const auto best = std::max_element(found->begin(), found->end(),
                                     [](const auto& x, const auto& y) { return x.inliers < y.inliers; });
  pair->matches = best->matches;
  pair->inliers = best->inliers;
  const common::Sim3d truth = kb->map_from_kf.Inverse() * ka->map_from_kf;  // query_from_match
  const common::Sim3d error = truth.Inverse() * best->query_from_match;
  pair->rotation_error_deg = common::RotationAngle(error.rotation) / kDegToRad;
  std::vector<double> rel;
  for (const Vector3d& p : best->points_in_match) {
    const Vector3d t = truth * p;
    rel.push_back((best->query_from_match * p - t).norm() / std::max(t.norm(), 1e-9));
  }
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  pair->translation_error_rel = rel.empty() ? 0.0 : rel[rel.size() / 2];
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

common::FeatureExtractionOptions RecallBenchmarkOptions::DefaultFeatures() {
  common::FeatureExtractionOptions f;  // as the enode's app.cc sets them
  f.max_features = 600;
  f.max_detections = 4 * f.max_features;
  return f;
}

mnode::OverlapDetectorOptions RecallBenchmarkOptions::DefaultDetector() {
  mnode::OverlapDetectorOptions d;
  d.threads = 0;  // the benchmark runs pairs in parallel instead
  return d;
}

Status RecallBenchmarkOptions::Check() const {
  if (shared_pairs < 0 || disjoint_pairs < 0) return Status::Error("recall: pair counts must be >= 0");
  if (views_per_reference < 1) return Status::Error("recall: views_per_reference must be >= 1");
  if (threads < 0) return Status::Error("recall: threads must be >= 0");
  if (!(min_shared > 0.0 && min_shared <= 1.0)) return Status::Error("recall: min_shared in (0, 1]");
  DSLAM_RETURN_IF_ERROR(features.Check());
  return detector.Check();
}

const char* PairKindName(PairKind kind) {
  switch (kind) {
    case PairKind::kShared: return "shared";
    case PairKind::kDisjointOtherScene: return "disjoint_other_scene";
    case PairKind::kDisjointSameScene: return "disjoint_same_scene";
  }
  return "?";
}

int RecallBin(const std::vector<double>& edges, double v) {
  if (edges.size() < 2 || v < edges.front() || v > edges.back()) return -1;
  for (size_t i = 1; i + 1 < edges.size(); ++i)
    if (v < edges[i]) return static_cast<int>(i) - 1;
  return static_cast<int>(edges.size()) - 2;
}

Result<RecallBenchmarkResult> RunRecallBenchmark(const RecallBenchmarkOptions& o) {
  DSLAM_RETURN_IF_ERROR(o.Check());
  const common::PinholeCamera camera = DefaultCamera(640, 480);
  std::vector<Scene> scenes;
  for (uint32_t scene_seed : {o.seed, o.seed + 1000}) {
    SceneOptions so;
    so.seed = scene_seed;
    so.texture_dir = o.texture_dir;
    Result<Scene> scene = BuildScene(so);
    if (!scene.ok()) return scene.status();
    scenes.push_back(std::move(*scene));
  }

  // Views and shared pairs, sampled on one thread (deterministic); one render task per
  // reference with its second views, one per pool view.
  RecallBenchmarkResult result;
  Sampler sampler{std::mt19937(o.seed)};
  std::vector<std::vector<int>> tasks;
  const int angle_bins = static_cast<int>(kRecallAngleEdgesDeg.size()) - 1;
  const int ratio_bins = static_cast<int>(kRecallRatioEdges.size()) - 1;
  for (int r = 0, made = 0; made < o.shared_pairs; ++r) {
    const int ref = static_cast<int>(result.views.size());
    result.views.push_back(SampleReference(r % 2, &sampler));
    tasks.push_back({ref});
    for (int k = 0; k < o.views_per_reference && made < o.shared_pairs; ++k, ++made) {
      RecallView second;
      RecallPair pair = SampleSecond(result.views[ref], made % angle_bins,
                                     (made / angle_bins + r) % ratio_bins, &sampler, &second);
      pair.view_a = ref;
      pair.view_b = static_cast<int>(result.views.size());
      result.views.push_back(second);
      tasks.back().push_back(pair.view_b);
      result.pairs.push_back(pair);
    }
  }
  for (int scene = 0; scene < 2; ++scene)
    for (int i = 0; i < (o.disjoint_pairs > 0 ? PoolViewsPerScene(o.disjoint_pairs) : 0); ++i) {
      tasks.push_back({static_cast<int>(result.views.size())});
      result.views.push_back(SamplePoolView(scene, &sampler));
    }

  const auto render_start = std::chrono::steady_clock::now();
  std::vector<common::KeyframePtr> keyframes(result.views.size());
  std::vector<cv::Mat> coarse(result.views.size());
  std::vector<Status> failures(tasks.size(), Status::Ok());
  common::WorkerPool pool(o.threads);
  pool.ParallelFor(static_cast<int>(tasks.size()), [&](int t) {
    const std::vector<int>& views = tasks[t];
    Rasteriser rasteriser(&scenes[result.views[views[0]].scene], camera);
    std::vector<cv::Mat> depth;
    for (int i : views) {
      RecallView& view = result.views[i];
      const RenderedFrame frame = rasteriser.Render(view.world_from_cam);
      Result<common::KeyframePtr> kf =
          MakeKeyframe(frame, view, camera, o.seed * 100003u + static_cast<uint32_t>(i), o, &view.wire_bytes);
      if (!kf.ok()) {
        failures[t] = kf.status();
        return;
      }
      keyframes[i] = *kf;
      view.features = static_cast<int>((*kf)->features.size());
      coarse[i] = CoarseDepth(frame.depth_m);
      depth.push_back(frame.depth_m);
    }
    // This task's shared pairs: the reference (first) with each second view.
    for (size_t k = 1; k < views.size(); ++k)
      for (RecallPair& pair : result.pairs)
        if (pair.view_a == views[0] && pair.view_b == views[k]) {
          const Rigid3d& pa = result.views[views[0]].world_from_cam;
          const Rigid3d& pb = result.views[views[k]].world_from_cam;
          pair.shared_ab = SharedFraction(depth[0], pa, depth[k], pb, camera, 2);
          pair.shared_ba = SharedFraction(depth[k], pb, depth[0], pa, camera, 2);
        }
  });
  for (const Status& s : failures)
    if (!s.ok()) return s;
  result.render_s = Seconds(render_start);

  // Disjoint pairs: other scene (any two views), same scene (checked by the geometry).
  std::vector<int> in_scene[2];
  for (int i = 0; i < static_cast<int>(result.views.size()); ++i)
    in_scene[result.views[i].scene].push_back(i);
  auto pick = [&](int scene) {
    const auto& v = in_scene[scene];
    return v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(sampler.rng)];
  };
  if (o.disjoint_pairs > 0 && (in_scene[0].empty() || in_scene[1].empty()))
    return Status::Error("recall: both scenes need views");
  for (int n = 0; n < o.disjoint_pairs; ++n) {
    RecallPair pair;
    pair.kind = PairKind::kDisjointOtherScene;
    pair.view_a = pick(n % 2);
    pair.view_b = pick(1 - n % 2);
    result.pairs.push_back(pair);
  }
  std::set<std::pair<int, int>> used;
  for (int n = 0, attempts = 0; n < o.disjoint_pairs && attempts < 200 * o.disjoint_pairs; ++attempts) {
    const int scene = attempts % 2;
    const int a = pick(scene), b = pick(scene);
    if (a == b || used.count({std::min(a, b), std::max(a, b)})) continue;
    const Rigid3d& pa = result.views[a].world_from_cam;
    const Rigid3d& pb = result.views[b].world_from_cam;
    if (MayBeSeenBy(coarse[a], pa, pb, camera) || MayBeSeenBy(coarse[b], pb, pa, camera)) continue;
    used.insert({std::min(a, b), std::max(a, b)});
    RecallPair pair;
    pair.kind = PairKind::kDisjointSameScene;
    pair.view_a = a;
    pair.view_b = b;
    result.pairs.push_back(pair);
    ++n;
  }

  const auto match_start = std::chrono::steady_clock::now();
  pool.ParallelFor(static_cast<int>(result.pairs.size()), [&](int i) {
    RecallPair& pair = result.pairs[i];
    Decide(*keyframes[pair.view_a], *keyframes[pair.view_b], pair.view_a, pair.view_b, o.detector, &pair);
  });
  result.match_s = Seconds(match_start);
  return result;
}

RecallTable TabulateRecall(const RecallBenchmarkResult& result, double min_shared) {
  const int angle_bins = static_cast<int>(kRecallAngleEdgesDeg.size()) - 1;
  const int ratio_bins = static_cast<int>(kRecallRatioEdges.size()) - 1;
  const int roll_bins = static_cast<int>(kRecallRollEdgesDeg.size()) - 1;
  RecallTable t;
  t.angle_ratio.assign(angle_bins, std::vector<RecallCount>(ratio_bins));
  t.angle.assign(angle_bins, {});
  t.roll_angle.assign(roll_bins, std::vector<RecallCount>(3));
  auto add = [](RecallCount* c, bool detected) {
    ++c->pairs;
    c->detected += detected;
  };
  for (const RecallPair& p : result.pairs) {
    if (p.kind == PairKind::kDisjointOtherScene) {
      add(&t.disjoint_other_scene, p.detected);
      continue;
    }
    if (p.kind == PairKind::kDisjointSameScene) {
      add(&t.disjoint_same_scene, p.detected);
      continue;
    }
    if (p.detected && (p.rotation_error_deg > 5.0 || p.translation_error_rel > 0.05)) ++t.wrong_transforms;
    if (p.Shared() < min_shared) {
      add(&t.low_shared, p.detected);
      continue;
    }
    const int a = RecallBin(kRecallAngleEdgesDeg, p.angle_deg);
    const int r = RecallBin(kRecallRatioEdges, p.distance_ratio);
    const int roll = RecallBin(kRecallRollEdgesDeg, p.roll_deg);
    CHECK(a >= 0 && r >= 0 && roll >= 0);
    add(&t.angle_ratio[a][r], p.detected);
    add(&t.angle[a], p.detected);
    add(&t.roll_angle[roll][std::min(2, static_cast<int>(p.angle_deg / 30.0))], p.detected);
    if (p.angle_deg <= 30.0) add(&t.up_to_30_deg, p.detected);
    else if (p.angle_deg <= 60.0) add(&t.from_30_to_60_deg, p.detected);
  }
  return t;
}

namespace {

std::string Cell(const RecallCount& c) {
  if (c.pairs == 0) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.0f %% (%d/%d)", 100.0 * c.Recall(), c.detected, c.pairs);
  return buf;
}

std::string Range(const std::vector<double>& edges, size_t i, const char* unit, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f-%.*f%s", decimals, edges[i], decimals, edges[i + 1], unit);
  return buf;
}

}  // namespace

std::string FormatRecallReport(const RecallBenchmarkResult& result, const RecallBenchmarkOptions& o) {
  const RecallTable t = TabulateRecall(result, o.min_shared);
  std::ostringstream md;
  int shared_pairs = 0;
  for (const RecallPair& p : result.pairs) shared_pairs += p.kind == PairKind::kShared;
  md << "# Overlap recall of the mnode (dslam-experiment recall)\n\n"
     << shared_pairs << " shared pairs (" << t.low_shared.pairs << " of them sharing less than "
     << 100 * o.min_shared << " %, reported apart), " << t.disjoint_other_scene.pairs
     << " disjoint pairs across scenes, " << t.disjoint_same_scene.pairs
     << " disjoint pairs within a scene; " << result.views.size() << " rendered keyframes, seed "
     << o.seed << ".\nShared = the larger of the two directional shared-surface fractions. "
     << "Recall = the mnode's OverlapDetector (default options) reports an overlap.\n\n";
  md << "## Recall by viewpoint angle and distance ratio (pairs sharing >= " << 100 * o.min_shared
     << " %)\n\n| angle \\ distance ratio |";
  for (size_t r = 0; r + 1 < kRecallRatioEdges.size(); ++r) md << " " << Range(kRecallRatioEdges, r, "x", 2) << " |";
  md << " all |\n|---|";
  for (size_t r = 0; r + 1 < kRecallRatioEdges.size(); ++r) md << "---|";
  md << "---|\n";
  for (size_t a = 0; a < t.angle.size(); ++a) {
    md << "| " << Range(kRecallAngleEdgesDeg, a, " deg", 0) << " |";
    for (const RecallCount& c : t.angle_ratio[a]) md << " " << Cell(c) << " |";
    md << " " << Cell(t.angle[a]) << " |\n";
  }
  md << "\n## Recall by roll (pairs sharing >= " << 100 * o.min_shared << " %)\n\n"
     << "| roll | angle 0-30 deg | 30-60 deg | 60-90 deg |\n|---|---|---|---|\n";
  for (size_t r = 0; r < t.roll_angle.size(); ++r) {
    md << "| " << Range(kRecallRollEdgesDeg, r, " deg", 0) << " |";
    for (const RecallCount& c : t.roll_angle[r]) md << " " << Cell(c) << " |";
    md << "\n";
  }
  md << "\n## Against the bars of issue 16\n\n| measure | value | bar |\n|---|---|---|\n"
     << "| recall, <= 30 deg, any roll | " << Cell(t.up_to_30_deg) << " | >= 90 % |\n"
     << "| recall, 30-60 deg, any roll | " << Cell(t.from_30_to_60_deg) << " | >= 60 % |\n"
     << "| false positives, disjoint pairs across scenes | " << t.disjoint_other_scene.detected << " of "
     << t.disjoint_other_scene.pairs << " | 0 |\n"
     << "| false positives, disjoint pairs within a scene | " << t.disjoint_same_scene.detected << " of "
     << t.disjoint_same_scene.pairs << " | 0 |\n"
     << "| detected shared pairs with a wrong Sim(3) (> 5 deg or > 5 % of depth) | " << t.wrong_transforms
     << " | 0 |\n"
     << "| recall, pairs sharing < " << 100 * o.min_shared << " % | " << Cell(t.low_shared) << " | - |\n";
  std::vector<size_t> bytes;
  std::vector<int> features;
  for (const RecallView& v : result.views) {
    bytes.push_back(v.wire_bytes);
    features.push_back(v.features);
  }
  if (!bytes.empty()) {
    std::nth_element(bytes.begin(), bytes.begin() + bytes.size() / 2, bytes.end());
    std::nth_element(features.begin(), features.begin() + features.size() / 2, features.end());
    md << "\nKeyframes on the wire: median " << bytes[bytes.size() / 2] / 1024.0 << " KB, median "
       << features[features.size() / 2] << " features received. Rendering and features "
       << result.render_s << " s, decisions " << result.match_s << " s (" << o.threads
       << " threads).\n";
  }
  return md.str();
}

Status SequencePairOptions::Check() const {
  DSLAM_RETURN_IF_ERROR(FindSequence(sequence_a).status());
  DSLAM_RETURN_IF_ERROR(FindSequence(sequence_b).status());
  if (!(seconds > 0.0) || !(step_s > 0.0)) return Status::Error("sequence pairs: seconds and step must be > 0");
  if (!(true_match_m > 0.0)) return Status::Error("sequence pairs: true_match_m must be > 0");
  return Status::Ok();
}

Result<std::vector<SequencePairRow>> RunSequencePairs(const SequencePairOptions& sp,
                                                      const RecallBenchmarkOptions& o) {
  DSLAM_RETURN_IF_ERROR(sp.Check());
  DSLAM_RETURN_IF_ERROR(o.Check());
  const common::PinholeCamera camera = DefaultCamera(640, 480);
  SceneOptions so;
  so.seed = o.seed;
  so.texture_dir = o.texture_dir;
  Result<Scene> scene = BuildScene(so);
  if (!scene.ok()) return scene.status();
  struct SequenceView {
    int sequence = 0;  // 0: a, 1: b
    double t_s = 0;
    RecallView view;
    common::KeyframePtr keyframe;
    cv::Mat depth;
  };
  std::vector<SequenceView> views;
  const int steps = static_cast<int>(std::floor(sp.seconds / sp.step_s + 1e-9));
  for (int s = 0; s < 2; ++s) {
    const SequenceSpec spec = *FindSequence(s == 0 ? sp.sequence_a : sp.sequence_b);
    for (int k = 0; k <= steps; ++k) {
      SequenceView v;
      v.sequence = s;
      v.t_s = k * sp.step_s;
      v.view.world_from_cam = WorldFromCam(spec, v.t_s);
      views.push_back(std::move(v));
    }
  }
  std::vector<Status> failures(views.size(), Status::Ok());
  common::WorkerPool pool(o.threads);
  pool.ParallelFor(static_cast<int>(views.size()), [&](int i) {
    SequenceView& v = views[i];
    Rasteriser rasteriser(&*scene, camera);
    const RenderedFrame frame = rasteriser.Render(v.view.world_from_cam);
    Result<common::KeyframePtr> kf =
        MakeKeyframe(frame, v.view, camera, o.seed * 100003u + static_cast<uint32_t>(i), o, &v.view.wire_bytes);
    if (!kf.ok()) {
      failures[i] = kf.status();
      return;
    }
    v.keyframe = *kf;
    v.depth = frame.depth_m;
  });
  for (const Status& s : failures)
    if (!s.ok()) return s;

  std::vector<SequencePairRow> rows;
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t j = 0; j < views.size(); ++j) {
      if (views[i].sequence != 0 || views[j].sequence != 1) continue;
      SequencePairRow row;
      row.t_a = views[i].t_s;
      row.t_b = views[j].t_s;
      row.decision.view_a = static_cast<int>(i);
      row.decision.view_b = static_cast<int>(j);
      const Rigid3d& pa = views[i].view.world_from_cam;
      const Rigid3d& pb = views[j].view.world_from_cam;
      row.decision.shared_ab = SharedFraction(views[i].depth, pa, views[j].depth, pb, camera, 4);
      row.decision.shared_ba = SharedFraction(views[j].depth, pb, views[i].depth, pa, camera, 4);
      if (row.decision.Shared() > 0.0) rows.push_back(row);
    }
  pool.ParallelFor(static_cast<int>(rows.size()), [&](int r) {
    SequencePairRow& row = rows[r];
    const common::Keyframe& a = *views[row.decision.view_a].keyframe;
    const common::Keyframe& b = *views[row.decision.view_b].keyframe;
    row.features_a = static_cast<int>(a.features.size());
    row.features_b = static_cast<int>(b.features.size());
    common::MatchOptions match;
    match.ratio = o.detector.database.ratio;
    match.mutual = false;
    const auto matches = common::MatchDescriptors(b.descriptors, a.descriptors, b.descriptor_type, match);
    if (matches.ok()) {
      row.ratio_matches = static_cast<int>(matches->size());
      for (const common::FeatureMatch& m : *matches) {
        const Vector3d in_b = b.map_from_kf * b.features[m.query].point_in_kf.cast<double>();
        const Vector3d in_a = a.map_from_kf * a.features[m.train].point_in_kf.cast<double>();
        row.true_matches += (in_a - in_b).norm() <= sp.true_match_m;
      }
    }
    Decide(a, b, row.decision.view_a, row.decision.view_b, o.detector, &row.decision);
  });
  return rows;
}

std::string FormatSequencePairs(const std::vector<SequencePairRow>& rows, const SequencePairOptions& sp,
                                const RecallBenchmarkOptions& o) {
  std::ostringstream md;
  int detected = 0;
  for (const SequencePairRow& r : rows) detected += r.decision.detected;
  md << "# Keyframe pairs along " << sp.sequence_a << " and " << sp.sequence_b
     << " (dslam-experiment recall --sequences)\n\n"
     << "Scene seed " << o.seed << ", a view of each sequence every " << sp.step_s << " s over "
     << sp.seconds << " s, as keyframes with ideal depth and the enode's features (" << o.features.max_features
     << " per keyframe, " << (o.codec.depth.max_features > 0 ? std::to_string(o.codec.depth.max_features) : "all")
     << " on the wire). " << rows.size() << " pairs share surface; the mnode's test finds " << detected
     << ". Matches: " << sp.sequence_b << "'s descriptors to " << sp.sequence_a
     << "'s, ratio " << o.detector.database.ratio << "; true: the two points within "
     << 100 * sp.true_match_m << " cm.\n\n"
     << "| t a (s) | t b (s) | shared | features a / b | ratio matches | true | detected | inliers |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  char line[256];
  for (const SequencePairRow& r : rows) {
    std::snprintf(line, sizeof(line), "| %.2f | %.2f | %.1f %% | %d / %d | %d | %d | %s | %d |\n", r.t_a, r.t_b,
                  100 * r.decision.Shared(), r.features_a, r.features_b, r.ratio_matches, r.true_matches,
                  r.decision.detected ? "yes" : "no", r.decision.inliers);
    md << line;
  }
  return md.str();
}

}  // namespace dslam::tools
