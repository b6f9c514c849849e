// Per-keyframe cost of the map journal (--save-map): a 640x480 keyframe and the pose graph
// that holds it, written as two records with a sync each (MapJournal::Append twice, as the
// optimisation thread did) or as one write with one sync (Append(keyframe, graph)). The
// journal lives in --journal_dir (default: the working directory; put it on the disk the
// enode writes its maps to: a tmpfs has no sync cost).
//   journal_bench --journal_dir=/path/on/disk
#include <benchmark/benchmark.h>

#include <filesystem>

#include "common/wire/map_file.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

std::string journal_dir = ".";  // set once by main

struct Sample {
  Keyframe keyframe = testing::MakeTestKeyframe(1, 0, 640, 480, 300);
  PoseGraph graph = testing::MakeTestPoseGraph(1, 100);
};

std::unique_ptr<MapJournal> NewJournal(const std::string& name) {
  auto journal = MapJournal::Create(journal_dir + "/" + name, 1);
  CHECK(journal.ok()) << journal.message();
  return std::move(journal).value();
}

void BM_JournalKeyframeTwoSyncs(benchmark::State& state) {
  const Sample s;
  auto journal = NewJournal("journal_bench_two.journal");
  for (auto _ : state) {
    CHECK(journal->Append(s.keyframe).ok());
    CHECK(journal->Append(s.graph).ok());
  }
  state.counters["syncs_per_keyframe"] =
      static_cast<double>(journal->syncs() - 1) / static_cast<double>(state.iterations());
  std::filesystem::remove(journal->path());
}
BENCHMARK(BM_JournalKeyframeTwoSyncs)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_JournalKeyframeOneSync(benchmark::State& state) {
  const Sample s;
  auto journal = NewJournal("journal_bench_one.journal");
  for (auto _ : state) CHECK(journal->Append(s.keyframe, s.graph).ok());
  state.counters["syncs_per_keyframe"] =
      static_cast<double>(journal->syncs() - 1) / static_cast<double>(state.iterations());
  std::filesystem::remove(journal->path());
}
BENCHMARK(BM_JournalKeyframeOneSync)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace dslam::common

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc > 1) dslam::common::journal_dir = argv[1];
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
