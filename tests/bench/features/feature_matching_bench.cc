// Speed of the mnode's overlap-detection inner loop: one incoming keyframe (250 SIFT
// descriptors) matched against N keyframe databases of 250 keyframes x 250 descriptors each,
// on one core; and RANSAC Sim(3) on 250 correspondences with 40% outliers.
// Descriptors are random SIFT-like vectors (non-negative, norm 512), with 100 of the query's
// descriptors planted as noisy copies of one database keyframe. Random vectors are a hard
// case for kd-trees (real SIFT descriptors are far more structured).
#include <algorithm>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "common/features/keyframe_database.h"
#include "common/features/ransac_sim3.h"
#include "textured_scene.h"

namespace dslam::common {
namespace {

constexpr int kKeyframesPerDatabase = 250;
constexpr int kFeaturesPerKeyframe = 250;

using test::RandomSiftDescriptors;

struct Fixture {
  std::vector<std::unique_ptr<KeyframeDatabase>> databases;
  std::unique_ptr<KeyframeDatabase> exact;  // the first database, searched exhaustively
  cv::Mat query;
};

using MatchSet = std::set<std::tuple<KeyframeId, int, int>>;  // (keyframe, query, train)
MatchSet AllMatches(const KeyframeDatabase& db, const cv::Mat& query) {
  MatchSet out;
  const Result<std::vector<KeyframeMatches>> r = db.Query(query, 1);
  CHECK(r.ok());
  for (const KeyframeMatches& km : *r)
    for (const FeatureMatch& m : km.matches) out.emplace(km.id, m.query, m.train);
  return out;
}

// Built once per database count and kept (building 16 x 62500 descriptors takes a while).
const Fixture& GetFixture(int num_databases, int checks) {
  static std::map<std::pair<int, int>, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[{num_databases, checks}];
  if (slot) return *slot;
  slot = std::make_unique<Fixture>();
  std::mt19937 rng(7);
  KeyframeDatabaseOptions options;
  options.checks = checks;
  KeyframeDatabaseOptions exact_options = options;
  exact_options.checks = -1;
  slot->exact = std::make_unique<KeyframeDatabase>(exact_options);
  cv::Mat planted;
  for (int n = 0; n < num_databases; ++n) {
    slot->databases.push_back(std::make_unique<KeyframeDatabase>(options));
    for (int k = 0; k < kKeyframesPerDatabase; ++k) {
      const cv::Mat d = RandomSiftDescriptors(kFeaturesPerKeyframe, &rng);
      if (n == 0 && k == 123) planted = d.rowRange(0, 100).clone();
      const KeyframeId id{static_cast<uint32_t>(n), static_cast<uint32_t>(k)};
      CHECK(slot->databases.back()->Add(id, d).ok());
      if (n == 0) CHECK(slot->exact->Add(id, d).ok());
    }
  }
  std::normal_distribution<float> noise(0.f, 12.f);
  for (int r = 0; r < planted.rows; ++r)
    for (int c = 0; c < 128; ++c)
      planted.at<float>(r, c) = std::max(0.f, planted.at<float>(r, c) + noise(rng));
  cv::vconcat(planted, RandomSiftDescriptors(kFeaturesPerKeyframe - planted.rows, &rng), slot->query);
  return *slot;
}

void BM_MatchKeyframeAgainstDatabases(benchmark::State& state) {
  const int num_databases = static_cast<int>(state.range(0));
  const int checks = static_cast<int>(state.range(1));
  const Fixture& f = GetFixture(num_databases, checks);
  size_t found = 0;
  for (auto _ : state) {
    found = 0;
    for (const auto& db : f.databases) {
      const Result<std::vector<KeyframeMatches>> r = db->Query(f.query, 10);
      found += r->size();
      benchmark::DoNotOptimize(r);
    }
  }
  // Recall of the planted keyframe (should be exactly 1 keyframe found with >= 10 matches).
  state.counters["keyframes_found"] = static_cast<double>(found);
  // Planted rows matched to their source row, out of 100; and the first database's
  // ratio-test matches (any keyframe) that the exhaustive search also finds.
  const MatchSet approx = AllMatches(*f.databases[0], f.query);
  const MatchSet exact = AllMatches(*f.exact, f.query);
  int planted = 0, common = 0;
  for (const auto& m : approx) {
    planted += std::get<0>(m) == KeyframeId{0, 123} && std::get<1>(m) == std::get<2>(m) &&
               std::get<1>(m) < 100;
    common += exact.count(m) > 0;
  }
  state.counters["planted_recall"] = planted / 100.0;
  state.counters["match_recall"] = exact.empty() ? 1.0 : static_cast<double>(common) / exact.size();
  state.counters["descriptors"] =
      static_cast<double>(num_databases) * kKeyframesPerDatabase * kFeaturesPerKeyframe;
}
BENCHMARK(BM_MatchKeyframeAgainstDatabases)
    ->ArgsProduct({{4, 8, 16}, {16, 32, 64}})
    ->ArgNames({"databases", "checks"})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true)
    ->ComputeStatistics("median", [](const std::vector<double>& v) {
      std::vector<double> s = v;
      std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
      return s[s.size() / 2];
    });

void BM_RansacSim3(benchmark::State& state) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Sim3d b_from_a(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized())),
                       Eigen::Vector3d(0.3, -0.2, 1.0), 1.7);
  std::vector<Eigen::Vector3d> a, b;
  const int n = static_cast<int>(state.range(0));
  for (int i = 0; i < n; ++i) {
    const double z = 3.0 + 2.0 * u(rng);
    a.emplace_back(z * 0.6 * u(rng), z * 0.45 * u(rng), z);
    b.push_back(i % 5 < 2 ? b_from_a * Eigen::Vector3d(3 * u(rng), 2 * u(rng), 3 + 2 * u(rng))
                          : Eigen::Vector3d(b_from_a * a.back() * (1.0 + 0.003 * u(rng))));
  }
  RansacSim3Options options;
  options.relative_threshold = 0.03;
  int inliers = 0;
  for (auto _ : state) {
    const Result<RansacSim3Result> r = EstimateSim3Ransac(a, b, options);
    inliers = static_cast<int>(r->inliers.size());
    benchmark::DoNotOptimize(r);
  }
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_RansacSim3)->Arg(100)->Arg(250)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace dslam::common

BENCHMARK_MAIN();
