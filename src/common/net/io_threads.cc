#include "common/net/io_threads.h"

#include <glog/logging.h>

namespace dslam::common {

IoThreads::IoThreads(int threads) : work_(boost::asio::make_work_guard(context_)) {
  const int n = threads < 1 ? 1 : threads;
  running_ = n;
  for (int i = 0; i < n; ++i) {
    threads_.emplace_back([this] {
      context_.run();  // handlers never throw: errors are Status values
      std::lock_guard<std::mutex> lock(mutex_);
      if (--running_ == 0) all_done_.notify_all();
    });
  }
}

IoThreads::~IoThreads() { Stop(); }

void IoThreads::Stop(std::chrono::milliseconds grace) {
  if (threads_.empty()) return;
  for (const std::thread& t : threads_)
    CHECK(t.get_id() != std::this_thread::get_id()) << "IoThreads::Stop from an io thread";
  work_.reset();
  {
    std::unique_lock<std::mutex> lock(mutex_);
    all_done_.wait_for(lock, grace, [&] { return running_ == 0; });
  }
  context_.stop();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
}

}  // namespace dslam::common
