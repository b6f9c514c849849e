// Ending a run from outside: SIGINT or SIGTERM. The handler does only what a handler may: it
// stores the signal number in an atomic and writes one byte to a self-pipe. A StopListener
// thread reads the pipe and does the work (log line, stop the input, cut the linger short).
// A second signal ends the process at once: _exit(128 + signal), nothing more is written.
#pragma once

#include <functional>
#include <thread>

#include "common/core/status.h"

namespace dslam::enode {

// Installs the handlers for this process (once, from main(); later calls do nothing).
common::Status InstallStopHandlers();

// The first stop signal's number; 0 while there was none.
int StopSignalReceived();

// Calls `on_stop(signal)` once, on a thread of its own, when a stop signal arrives (also one
// that arrived before it was made). Without installed handlers it never calls.
class StopListener {
 public:
  explicit StopListener(std::function<void(int signal)> on_stop);
  ~StopListener();  // ends the thread (without calling on_stop)
  StopListener(const StopListener&) = delete;
  StopListener& operator=(const StopListener&) = delete;

 private:
  int wake_[2] = {-1, -1};  // the destructor writes to wake_[1]
  std::thread thread_;
};

}  // namespace dslam::enode
