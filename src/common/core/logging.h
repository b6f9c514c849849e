// Logging set-up shared by every executable. Every line carries the node id and module:
// use DSLAM_LOG(INFO, "tracking") << ...; per-frame detail goes to VLOG.
#pragma once

#include <string>

#include <glog/logging.h>

namespace dslam::common {

// Initialises glog to stderr for a program; call once from main().
void InitLogging(const char* argv0);

// Sets the node id printed in every tagged log line of this process.
void SetLogNodeId(int node_id);
int LogNodeId();

}  // namespace dslam::common

#define DSLAM_LOG(severity, module) \
  LOG(severity) << "[node " << ::dslam::common::LogNodeId() << "][" << (module) << "] "
#define DSLAM_VLOG(level, module) \
  VLOG(level) << "[node " << ::dslam::common::LogNodeId() << "][" << (module) << "] "
