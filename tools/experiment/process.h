// Child processes for the experiment driver: spawn with output to a log file, wait, signal.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::tools {

common::Result<pid_t> Spawn(const std::vector<std::string>& argv, const std::string& log_path);
// Exit code, or 128 + signal number when killed by a signal.
int WaitFor(pid_t pid);
void Terminate(pid_t pid);  // SIGTERM, then wait
// A TCP port on 127.0.0.1 that was free a moment ago.
int FreePort();

}  // namespace dslam::tools
