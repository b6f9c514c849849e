#include "enode/stop_signal.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

namespace dslam::enode {
namespace {

// Process-wide because signal handlers are: written by the handler only.
std::atomic<int> g_signal{0};
int g_pipe[2] = {-1, -1};  // set once by InstallStopHandlers, before the handlers
static_assert(std::atomic<int>::is_always_lock_free, "the handler needs a lock-free atomic");

extern "C" void OnStopSignal(int signal) {
  int none = 0;
  if (!g_signal.compare_exchange_strong(none, signal)) _exit(128 + signal);
  const int saved_errno = errno;
  const char byte = 1;
  [[maybe_unused]] const ssize_t n = write(g_pipe[1], &byte, 1);
  errno = saved_errno;
}

}  // namespace

common::Status InstallStopHandlers() {
  if (g_pipe[0] >= 0) return common::Status::Ok();
  if (pipe2(g_pipe, O_CLOEXEC | O_NONBLOCK) != 0)
    return common::Status::Error(std::string("stop signals: pipe: ") + std::strerror(errno));
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  for (int signal : {SIGINT, SIGTERM})
    if (sigaction(signal, &action, nullptr) != 0)
      return common::Status::Error(std::string("stop signals: sigaction: ") + std::strerror(errno));
  return common::Status::Ok();
}

int StopSignalReceived() { return g_signal.load(); }

StopListener::StopListener(std::function<void(int signal)> on_stop) {
  if (g_pipe[0] < 0 || pipe2(wake_, O_CLOEXEC) != 0) return;
  thread_ = std::thread([this, on_stop = std::move(on_stop)] {
    pollfd fds[2] = {{g_pipe[0], POLLIN, 0}, {wake_[0], POLLIN, 0}};
    // A signal before this thread started has left its byte in the pipe.
    while (true) {
      if (poll(fds, 2, -1) < 0) {
        if (errno == EINTR) continue;
        return;
      }
      if (fds[1].revents != 0) return;
      if (fds[0].revents != 0) break;
    }
    on_stop(g_signal.load());
    // Only the destructor ends the thread from here (a second signal ends the process).
    pollfd wake = {wake_[0], POLLIN, 0};
    while (poll(&wake, 1, -1) < 0 && errno == EINTR) {
    }
  });
}

StopListener::~StopListener() {
  if (thread_.joinable()) {
    const char byte = 1;
    [[maybe_unused]] const ssize_t n = write(wake_[1], &byte, 1);
    thread_.join();
  }
  for (int fd : wake_)
    if (fd >= 0) close(fd);
}

}  // namespace dslam::enode
