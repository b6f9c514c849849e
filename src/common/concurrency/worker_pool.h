// A fixed set of worker threads running batches: ParallelFor(n, fn) calls fn(i) for
// i in [0, n) on the workers and returns when all are done. With 0 workers it runs inline.
// Workers block on a queue between batches; no polling.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "common/concurrency/bounded_queue.h"

namespace dslam::common {

class WorkerPool {
 public:
  explicit WorkerPool(int threads) : tasks_(1024) {
    for (int i = 0; i < threads; ++i)
      workers_.emplace_back([this] {
        while (auto task = tasks_.Pop()) (*task)();
      });
  }
  ~WorkerPool() {
    tasks_.Close();
    for (auto& w : workers_) w.join();
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()); }

  void ParallelFor(int n, const std::function<void(int)>& fn) {
    if (workers_.empty() || n <= 1) {
      for (int i = 0; i < n; ++i) fn(i);
      return;
    }
    std::mutex mutex;
    std::condition_variable done;
    int remaining = n;
    for (int i = 0; i < n; ++i) {
      tasks_.Push([&, i] {
        fn(i);
        std::lock_guard<std::mutex> lock(mutex);
        if (--remaining == 0) done.notify_one();
      });
    }
    std::unique_lock<std::mutex> lock(mutex);
    done.wait(lock, [&] { return remaining == 0; });
  }

 private:
  BoundedQueue<std::function<void()>> tasks_;
  std::vector<std::thread> workers_;
};

}  // namespace dslam::common
