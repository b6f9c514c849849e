// App::CurrentView: what the web view shows (mnode/http/view_state.h). Copies shared pointers
// out of the store under its short lock, then reads the keyframes without any lock (they are
// immutable); called on the web server's thread.
#include <algorithm>

#include "common/net/endpoint.h"
#include "mnode/app.h"

namespace dslam::mnode {

MnodeView App::CurrentView() const {
  MnodeView view;
  view.status = CurrentStatus();
  for (uint32_t node : store_.Nodes()) {
    const std::vector<common::KeyframePtr> keyframes = store_.Keyframes(node);
    std::map<common::KeyframeId, Eigen::Vector3d> optimised;
    if (const auto graph = store_.PoseGraph(node))
      for (const common::PoseGraphVertex& v : graph->vertices)
        if (common::MapOwner(v.id.node) == node) optimised[v.id] = v.map_from_kf.translation;
    std::vector<ViewKeyframe>& out = view.keyframes[node];
    out.reserve(keyframes.size());
    for (const common::KeyframePtr& kf : keyframes) {
      const auto it = optimised.find(kf->id);
      out.push_back({kf->id.node, kf->id.local, kf->timestamp_s,
                     it != optimised.end() ? it->second : kf->map_from_kf.translation});
    }
  }
  std::lock_guard<std::mutex> lock(merges_mutex_);
  view.merges = merges_;
  return view;
}

std::string App::http_address() const {
  if (options_.http.empty() || web_.port() == 0) return "";
  return http_host_ + ":" + std::to_string(web_.port());
}

}  // namespace dslam::mnode
