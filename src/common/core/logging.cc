#include "common/core/logging.h"

#include <atomic>

namespace dslam::common {
namespace {
std::atomic<int> g_node_id{0};
}

void InitLogging(const char* argv0) {
  static bool initialised = false;
  if (initialised) return;
  initialised = true;
  FLAGS_logtostderr = true;
  FLAGS_colorlogtostderr = false;
  google::InitGoogleLogging(argv0);
}

void SetLogNodeId(int node_id) { g_node_id.store(node_id); }
int LogNodeId() { return g_node_id.load(); }

}  // namespace dslam::common
