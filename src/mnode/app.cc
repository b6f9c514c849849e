#include "mnode/app.h"

#include <pthread.h>

#include <csignal>
#include <filesystem>

#include "common/core/logging.h"
#include "common/net/auth.h"
#include "common/net/endpoint.h"

namespace dslam::mnode {
namespace {
constexpr const char* kModule = "app";
}

common::Status AppOptions::Check() const {
  auto endpoint = common::ParseHostPort(listen);
  if (!endpoint.ok()) return endpoint.status().WithContext("--listen");
  if (threads < 1 || threads > 256) return common::Status::Error("--threads must be 1..256");
  if (merge_threshold < 1) return common::Status::Error("--merge-threshold must be >= 1");
  if (!(young_fallback >= 1)) return common::Status::Error("--young-fallback must be >= 1");
  if (pending_queries < 0) return common::Status::Error("--pending-queries must be >= 0");
  if (!(max_query_wait_ms >= 0)) return common::Status::Error("--max-query-wait-ms must be >= 0");
  if (candidates_per_database < 1) return common::Status::Error("--candidates-per-database must be >= 1");
  if (!common::IsValidNodeId(static_cast<uint32_t>(node_id)) || node_id < 0)
    return common::Status::Error("--node-id must be 1.." + std::to_string(common::kMaxNodeId));
  if (out_dir.empty()) return common::Status::Error("--out must not be empty");
  if (max_messages_per_s < 0) return common::Status::Error("--max-msg-rate must be >= 0");
  if (!http.empty()) {
    auto web = common::ParseHostPort(http);
    if (!web.ok()) return web.status().WithContext("--http");
  }
  return common::Status::Ok();
}

common::Status App::Start() {
  DSLAM_RETURN_IF_ERROR(options_.Check());
  std::error_code ec;
  std::filesystem::create_directories(options_.out_dir, ec);
  events_path_ = options_.out_dir + "/events.jsonl";
  DSLAM_RETURN_IF_ERROR(events_.Open(events_path_));
  common::ConnectionOptions connection = options_.connection;
  if (options_.max_messages_per_s > 0) {
    connection.max_messages_per_s = options_.max_messages_per_s;
    connection.max_messages_burst = 2 * options_.max_messages_per_s;
  }
  std::string web_token;
  if (!options_.key_file.empty()) {
    auto key = common::LoadKeyFile(options_.key_file);
    if (!key.ok()) return key.status().WithContext("--key-file");
    connection.auth_key = std::move(key).value();
    web_token = WebToken(connection.auth_key);
  } else {
    DSLAM_LOG(WARNING, kModule) << "no --key-file: enodes are not authenticated (trusted "
                                   "networks only, docs/faults.md)";
  }
  if (options_.tls.enabled()) {
    auto tls = common::TlsContext::Load(options_.tls, common::TlsUse::kAccept);
    if (!tls.ok()) return tls.status().WithContext("TLS");
    connection.tls = std::move(tls).value();
    DSLAM_LOG(INFO, kModule) << "TLS on: " << connection.tls->summary();
  }
  OverlapModuleOptions overlap;
  overlap.detector.threads = options_.threads;
  overlap.detector.candidates_per_database = options_.candidates_per_database;
  overlap.fusion.merge_threshold = options_.merge_threshold;
  overlap.fusion.young_fallback_factor = options_.young_fallback;
  overlap.fusion.edges_after_merge = options_.edges_after_merge;
  overlap.fusion.ray_refit = options_.ray_refit;
  overlap.pending_per_node = static_cast<size_t>(options_.pending_queries);
  overlap.max_wait_ms = options_.max_query_wait_ms;
  overlap_ = std::make_unique<OverlapModule>(overlap, this, &events_);
  std::vector<KeyframeSink*> sinks;
  if (!options_.state_dir.empty()) {
    state_ = std::make_unique<StateStore>();
    DSLAM_RETURN_IF_ERROR(state_->Open(options_.state_dir));
    DSLAM_RETURN_IF_ERROR(RestoreState(overlap_.get()));
    overlap_->SetOverlapJournal([this](const std::vector<DetectedOverlap>& overlaps) {
      const common::Status recorded = state_->RecordOverlaps(overlaps);
      if (!recorded.ok()) DSLAM_LOG(ERROR, kModule) << "overlaps not persisted: " << recorded.message();
    });
    sinks.push_back(state_.get());  // persisted before any other sink sees it (and the ack)
  }
  overlap_->Start();
  for (const auto& node : store_.Nodes())
    if (auto graph = store_.PoseGraph(node)) overlap_->OnPoseGraph(graph);
  sinks.insert(sinks.end(), sinks_.begin(), sinks_.end());
  sinks.push_back(overlap_.get());
  input_ = std::make_unique<InputModule>(&store_, sinks);
  input_->SetStoreFilter(&OverlapModule::MatchingCopy);
  input_->SetAckSink([this](uint32_t node, uint64_t session, uint64_t sequence) {
    const common::Status status = server_.SendAck(node, session, sequence);
    if (!status.ok()) DSLAM_VLOG(1, kModule) << "no ack #" << sequence << ": " << status.message();
  });
  input_->Start();

  const auto endpoint = common::ParseHostPort(options_.listen).value();
  common::ServerOptions server;
  server.host = endpoint.host;
  server.port = endpoint.port;
  server.node_id = static_cast<uint32_t>(options_.node_id);
  server.role = common::NodeRole::kMnode;
  server.accepted_roles = {common::NodeRole::kEnode};
  server.io_threads = options_.io_threads;
  server.connection = connection;
  server.acknowledges = true;  // the input module acks what it stored and persisted
  common::ServerCallbacks callbacks;
  callbacks.on_connected = [this](const common::PeerInfo& peer) {
    DSLAM_LOG(INFO, kModule) << "enode " << peer.node_id << " connected from " << peer.remote
                             << " (merge listener '" << peer.listen_address << "')";
    events_.Write("node_connected", JsonObject()
                                        .Add("node", peer.node_id)
                                        .Add("remote", peer.remote)
                                        .Add("listen_address", peer.listen_address));
    overlap_->SetNodeAddress(peer.node_id, peer.listen_address);
    {
      std::lock_guard<std::mutex> lock(overload_mutex_);
      overloaded_.erase(peer.node_id);
    }
    input_->NodeConnected(peer.node_id);
  };
  callbacks.on_message = [this](const common::PeerInfo& peer, common::Envelope envelope) {
    OnData(peer, std::move(envelope));
  };
  callbacks.on_disconnected = [this](const common::PeerInfo& peer, const common::Status& why) {
    DSLAM_LOG(INFO, kModule) << "enode " << peer.node_id << " disconnected: " << why.message()
                             << "; marked offline, its " << store_.KeyframeCount(peer.node_id)
                             << " keyframes are kept";
    events_.Write("node_disconnected",
                  JsonObject().Add("node", peer.node_id).Add("reason", why.message()));
    events_.Write("node_offline",
                  JsonObject()
                      .Add("node", peer.node_id)
                      .Add("keyframes", static_cast<int64_t>(store_.KeyframeCount(peer.node_id))));
    input_->NodeDisconnected(peer.node_id);
  };
  const common::Status status = server_.Start(server, std::move(callbacks));
  if (!status.ok()) {
    input_->Stop();
    overlap_->Stop();
    return status;
  }
  started_ = true;
  started_at_ = std::chrono::steady_clock::now();
  if (!options_.http.empty()) {
    const auto web = common::ParseHostPort(options_.http).value();
    WebServerOptions w;
    w.host = web.host;
    w.port = web.port;
    w.token = web_token;
    w.events_path = events_path_;
    w.final_page = options_.out_dir + "/view.html";
    http_host_ = web.host;  // before the web thread reads it
    const common::Status serving = web_.Start(w, [this] { return CurrentView(); });
    if (!serving.ok()) {
      Stop();
      return serving;
    }
    DSLAM_LOG(INFO, kModule) << "web view on http://" << http_address() << "/"
                             << (web_token.empty() ? ""
                                                   : " (asks for the token: mnode --key-file "
                                                     "FILE --web-token prints it)");
    events_.Write("web_view", JsonObject().Add("address", http_address()));
  }
  if (!options_.status_file.empty() || options_.status_terminal) {
    const common::Status reporting =
        status_.Start({options_.status_file, options_.status_terminal, 1.0},
                      [this] { return CurrentStatus(); });
    if (!reporting.ok()) {
      Stop();
      return reporting;
    }
  }
  DSLAM_LOG(INFO, kModule) << "mnode " << options_.node_id << " listening on " << endpoint.host
                           << ":" << server_.port() << ", " << options_.threads
                           << " matching threads, merge threshold " << options_.merge_threshold
                           << ", at most " << options_.pending_queries
                           << " overlap queries pending per node"
                           << ", events in " << events_path_;
  events_.Write("mnode_started", JsonObject()
                                     .Add("node", static_cast<uint32_t>(options_.node_id))
                                     .Add("listen", endpoint.host + ":" + std::to_string(server_.port())));
  return common::Status::Ok();
}

common::Status App::RestoreState(OverlapModule* overlap) {
  auto loaded = state_->Load();
  if (!loaded.ok()) return loaded.status().WithContext("--state-dir " + options_.state_dir);
  for (const auto& kf : loaded->keyframes) store_.Add(OverlapModule::MatchingCopy(kf));
  for (const auto& graph : loaded->pose_graphs) store_.SetPoseGraph(graph->node, graph);
  overlap->Restore(*loaded);
  restored_keyframes_ = loaded->keyframes.size();
  restored_overlaps_ = loaded->overlaps.size();
  DSLAM_LOG(INFO, kModule) << "restored " << loaded->keyframes.size() << " keyframes, "
                           << loaded->pose_graphs.size() << " pose graphs, "
                           << loaded->merges.size() << " merges (" << loaded->merge_commands.size()
                           << " commands kept), " << loaded->loops.size() << " loop closures, "
                           << loaded->overlaps.size() << " overlaps between nodes from "
                           << options_.state_dir << " ("
                           << loaded->skipped_files << " files skipped)";
  events_.Write("state_restored",
                JsonObject()
                    .Add("keyframes", static_cast<int64_t>(loaded->keyframes.size()))
                    .Add("pose_graphs", static_cast<int64_t>(loaded->pose_graphs.size()))
                    .Add("merges", static_cast<int64_t>(loaded->merges.size()))
                    .Add("loops", static_cast<int64_t>(loaded->loops.size()))
                    .Add("overlaps", static_cast<int64_t>(loaded->overlaps.size())));
  return common::Status::Ok();
}

// On an io thread. A keyframe or pose graph the input queue cannot take is not acknowledged;
// acking a later one would skip it (acks are cumulative), so the link is closed instead and
// the enode's outbox sends the backlog again after reconnecting. Never silent.
void App::OnData(const common::PeerInfo& peer, common::Envelope envelope) {
  const bool data = std::holds_alternative<common::Keyframe>(envelope.payload) ||
                    std::holds_alternative<common::PoseGraph>(envelope.payload);
  {
    std::lock_guard<std::mutex> lock(overload_mutex_);
    if (overloaded_.count(peer.node_id)) return;  // the rest of a link being closed
  }
  if (const auto* kf = std::get_if<common::Keyframe>(&envelope.payload))
    overlap_->NoteArrival(kf->id, std::chrono::steady_clock::now());
  const char* name = common::MessageName(envelope.payload);
  if (input_->Submit(peer.node_id, std::move(envelope.payload), envelope.sequence, peer.session) ||
      !data)
    return;
  {
    std::lock_guard<std::mutex> lock(overload_mutex_);
    overloaded_.insert(peer.node_id);
  }
  DSLAM_LOG(WARNING, kModule) << "input queue full: " << name << " #" << envelope.sequence
                              << " of node " << peer.node_id
                              << " not taken; closing the link so that it resends";
  server_.Disconnect(peer.node_id, "mnode overloaded (input queue full)");
}

common::Status App::Run() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  // Blocked before any thread starts, so every thread inherits the mask and only
  // sigwait() below sees the signals.
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  DSLAM_RETURN_IF_ERROR(Start());
  int signal_number = 0;
  sigwait(&signals, &signal_number);
  DSLAM_LOG(INFO, kModule) << "signal " << signal_number << ": shutting down";
  Stop();
  return common::Status::Ok();
}

void App::Stop() {
  if (!started_) return;
  started_ = false;
  status_.Stop();  // writes the last status, before the modules go away
  web_.Stop();     // and the web view's final page (DIR/view.html)
  server_.Stop();  // no more callbacks after this
  input_->Stop();
  overlap_->Stop();
  const OverlapModuleStats stats = overlap_->stats();
  DSLAM_LOG(INFO, kModule) << stats.keyframes << " keyframes matched (median " << stats.match_ms_median
                           << " ms, p95 " << stats.match_ms_p95 << " ms; arrival to decision median "
                           << stats.decision_ms_median << " ms, p95 " << stats.decision_ms_p95
                           << " ms, max " << stats.decision_ms_max << " ms), " << stats.shed
                           << " queries shed, " << stats.loop_closures << " loop closures, "
                           << stats.merges << " merges, " << stats.inter_map_edges
                           << " edges between merged maps";
  events_.Write("mnode_stopped", JsonObject()
                                     .Add("node", static_cast<uint32_t>(options_.node_id))
                                     .Add("keyframes", static_cast<int64_t>(stats.keyframes))
                                     .Add("match_ms_median", stats.match_ms_median)
                                     .Add("match_ms_p95", stats.match_ms_p95)
                                     .Add("decision_ms_median", stats.decision_ms_median)
                                     .Add("decision_ms_p95", stats.decision_ms_p95)
                                     .Add("decision_ms_max", stats.decision_ms_max)
                                     .Add("shed_queries", static_cast<int64_t>(stats.shed))
                                     .Add("loop_closures", stats.loop_closures)
                                     .Add("inter_map_edges", stats.inter_map_edges));
  DSLAM_LOG(INFO, kModule) << "stopped";
}

common::Status App::SendLoopClosure(uint32_t node, const common::LoopClosureCommand& c) {
  if (state_) {  // recorded before it is sent: a restart never issues it again
    const common::Status recorded = state_->RecordLoop(c.a, c.b, c.inliers);
    if (!recorded.ok()) DSLAM_LOG(ERROR, kModule) << recorded.message();
  }
  return server_.Send(node, c, common::Priority::kControl);
}

common::Status App::SendMerge(uint32_t node, const common::MergeCommand& c) {
  {  // each merge is sent to both nodes: the view keeps it once
    std::lock_guard<std::mutex> lock(merges_mutex_);
    const uint32_t a = std::min(node, c.peer_node), b = std::max(node, c.peer_node);
    bool known = false;
    for (const ViewMerge& m : merges_) known |= m.node_a == a && m.node_b == b;
    const double t_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_at_).count();
    if (!known)
      merges_.push_back(
          {t_s, a, b, a == node ? c.own_map_from_peer_map : c.own_map_from_peer_map.Inverse()});
  }
  if (state_) {  // a command sent again with a new peer address is rewritten with it
    const common::Status recorded = state_->UpdateMergeCommand(node, c);
    if (!recorded.ok()) DSLAM_LOG(ERROR, kModule) << recorded.message();
  }
  return server_.Send(node, c, common::Priority::kControl);
}

common::Status App::RecordMerge(uint32_t node_a, const common::MergeCommand& to_a, uint32_t node_b,
                                const common::MergeCommand& to_b) {
  return state_ ? state_->RecordMerge(node_a, to_a, node_b, to_b) : common::Status::Ok();
}

}  // namespace dslam::mnode
