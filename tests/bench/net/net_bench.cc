// Loopback throughput of the link (Server <- Client), with encode + frame + decode included,
// and the keyframe codec alone. Reports MB/s (bytes_per_second) and messages/s
// (items_per_second). Run: build-net/bin/net_bench
#include <benchmark/benchmark.h>

#include <condition_variable>
#include <mutex>

#include "common/net/client.h"
#include "common/net/server.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

class Loopback {
 public:
  Loopback() {
    ServerOptions options;
    options.node_id = 100;
    options.connection.queue.max_bulk_messages = 1 << 20;
    ServerCallbacks callbacks;
    callbacks.on_message = [this](const PeerInfo&, Envelope) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++received_;
      cv_.notify_all();
    };
    CHECK(server_.Start(options, callbacks).ok());
    ClientOptions client;
    client.port = server_.port();
    client.node_id = 1;
    client.connection.queue.max_bulk_messages = 1 << 20;
    client.connection.queue.max_bulk_bytes = size_t{4} << 30;
    ClientCallbacks cc;
    cc.on_connected = [this](const HelloAck&) {
      std::lock_guard<std::mutex> lock(mutex_);
      up_ = true;
      cv_.notify_all();
    };
    CHECK(client_.Start(client, cc).ok());
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return up_; });
  }
  // Sends `count` messages and waits until the server decoded all of them.
  void Run(const Message& message, Priority priority, int count) {
    uint64_t target;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      target = received_ + count;
    }
    for (int i = 0; i < count; ++i) CHECK(client_.Send(message, priority).ok());
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return received_ >= target; });
  }
  uint64_t bytes_sent() const { return client_.stats().bytes_sent.load(); }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  uint64_t received_ = 0;  // guarded by mutex_
  bool up_ = false;        // guarded by mutex_
  Server server_;
  Client client_;
};

void RunLoopback(benchmark::State& state, const Message& message, Priority priority, int batch) {
  Loopback loopback;
  const uint64_t start = loopback.bytes_sent();
  for (auto _ : state) loopback.Run(message, priority, batch);
  state.SetItemsProcessed(state.iterations() * batch);
  state.SetBytesProcessed(static_cast<int64_t>(loopback.bytes_sent() - start));
}

void BM_LoopbackKeyframe640x480(benchmark::State& state) {
  RunLoopback(state, testing::MakeTestKeyframe(1, 0), Priority::kBulk, 4);
}
void BM_LoopbackPoseGraph1000(benchmark::State& state) {
  RunLoopback(state, testing::MakeTestPoseGraph(1, 1000), Priority::kBulk, 16);
}
void BM_LoopbackSmallCommand(benchmark::State& state) {
  RunLoopback(state, testing::MakeTestLoopClosure(1), Priority::kControl, 1000);
}
void BM_EncodeKeyframe640x480(benchmark::State& state) {
  const Keyframe kf = testing::MakeTestKeyframe(1, 0);
  size_t bytes = 0;
  for (auto _ : state) {
    auto encoded = Encode(Envelope{kProtocolVersion, 1, 1, kf});
    bytes = encoded->size();
    benchmark::DoNotOptimize(encoded);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["wire_bytes"] = static_cast<double>(bytes);
}
void BM_DecodeKeyframe640x480(benchmark::State& state) {
  const std::string bytes =
      Encode(Envelope{kProtocolVersion, 1, 1, testing::MakeTestKeyframe(1, 0)}).value();
  for (auto _ : state) benchmark::DoNotOptimize(Decode(bytes));
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_LoopbackKeyframe640x480)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoopbackPoseGraph1000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoopbackSmallCommand)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_EncodeKeyframe640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeKeyframe640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dslam::common

BENCHMARK_MAIN();
