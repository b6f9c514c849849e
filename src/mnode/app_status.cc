// App::CurrentStatus: the mnode's live status, collected from the store, the server and
// the overlap module (any thread; see mnode/status/status_report.h).
#include "common/net/endpoint.h"
#include "mnode/app.h"

namespace dslam::mnode {

MnodeStatus App::CurrentStatus() const {
  MnodeStatus s;
  s.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_at_).count();
  s.listen = options_.listen;
  if (const auto endpoint = common::ParseHostPort(options_.listen); endpoint.ok())
    s.listen = endpoint->host + ":" + std::to_string(server_.port());
  s.web = http_address();
  s.merge_threshold = options_.merge_threshold;
  std::map<uint32_t, NodeStatus> nodes;
  for (uint32_t node : store_.Nodes()) {
    nodes[node].node = node;
    nodes[node].keyframes = store_.KeyframeCount(node);
  }
  for (const common::PeerInfo& peer : server_.Peers()) {
    nodes[peer.node_id].node = peer.node_id;
    nodes[peer.node_id].connected = true;
  }
  {
    std::lock_guard<std::mutex> lock(traffic_mutex_);
    for (const common::PeerTraffic& t : server_.Traffic()) {
      Traffic& total = traffic_[t.node_id];
      if (total.session != t.session) {  // a new connection: the old one's counts are final
        total.past_bytes += total.bytes;
        total.past_messages += total.messages;
        total.session = t.session;
      }
      total.bytes = t.bytes_received;
      total.messages = t.messages_received;
    }
    for (const auto& [node, total] : traffic_) {
      nodes[node].node = node;
      nodes[node].bytes_received = total.past_bytes + total.bytes;
      nodes[node].messages_received = total.past_messages + total.messages;
    }
  }
  for (const auto& [node, n] : nodes) s.nodes.push_back(n);
  if (overlap_) {
    const OverlapModuleStats stats = overlap_->stats();
    s.keyframes_matched = stats.keyframes;
    s.merges_issued = stats.merges;
    s.loop_closures_issued = stats.loop_closures;
    s.inter_map_edges_issued = stats.inter_map_edges;
    s.decision_ms_p50 = stats.decision_ms_median;
    s.decision_ms_p95 = stats.decision_ms_p95;
    s.decision_ms_max = stats.decision_ms_max;
    s.decision_ms_recent_p95 = stats.decision_ms_recent_p95;
    s.shed_queries = stats.shed;
    s.pending_queries = stats.pending;
    s.pending_queries_max = stats.pending_max;
    for (NodeStatus& n : s.nodes)
      if (auto it = stats.shed_per_node.find(n.node); it != stats.shed_per_node.end())
        n.shed_queries = it->second;
    for (const auto& e : stats.edges) s.edges.push_back({e.a, e.b, e.weight, e.joined, e.moved_deg});
  }
  return s;
}

}  // namespace dslam::mnode
