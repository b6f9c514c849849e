// An io_context with its own threads. Stop() lets pending handlers finish (bounded grace
// period), then stops the context and joins every thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>

namespace dslam::common {

class IoThreads {
 public:
  explicit IoThreads(int threads);
  ~IoThreads();
  IoThreads(const IoThreads&) = delete;
  IoThreads& operator=(const IoThreads&) = delete;

  boost::asio::io_context& context() { return context_; }
  // Idempotent. Must not be called from one of the io threads.
  void Stop(std::chrono::milliseconds grace = std::chrono::milliseconds(2000));

 private:
  boost::asio::io_context context_;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable all_done_;
  int running_ = 0;  // guarded by mutex_
};

}  // namespace dslam::common
