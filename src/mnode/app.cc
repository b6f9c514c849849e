#include "mnode/app.h"

#include <pthread.h>

#include <csignal>
#include <filesystem>

#include "common/core/logging.h"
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
  if (!common::IsValidNodeId(static_cast<uint32_t>(node_id)) || node_id < 0)
    return common::Status::Error("--node-id must be 1.." + std::to_string(common::kMaxNodeId));
  if (out_dir.empty()) return common::Status::Error("--out must not be empty");
  return common::Status::Ok();
}

common::Status App::Start() {
  DSLAM_RETURN_IF_ERROR(options_.Check());
  std::error_code ec;
  std::filesystem::create_directories(options_.out_dir, ec);
  events_path_ = options_.out_dir + "/events.jsonl";
  DSLAM_RETURN_IF_ERROR(events_.Open(events_path_));
  OverlapModuleOptions overlap;
  overlap.detector.threads = options_.threads;
  overlap.fusion.merge_threshold = options_.merge_threshold;
  overlap_ = std::make_unique<OverlapModule>(overlap, this, &events_);
  overlap_->Start();
  std::vector<KeyframeSink*> sinks = sinks_;
  sinks.push_back(overlap_.get());
  input_ = std::make_unique<InputModule>(&store_, sinks);
  input_->Start();

  const auto endpoint = common::ParseHostPort(options_.listen).value();
  common::ServerOptions server;
  server.host = endpoint.host;
  server.port = endpoint.port;
  server.node_id = static_cast<uint32_t>(options_.node_id);
  server.role = common::NodeRole::kMnode;
  server.accepted_roles = {common::NodeRole::kEnode};
  server.io_threads = options_.io_threads;
  server.connection = options_.connection;
  common::ServerCallbacks callbacks;
  callbacks.on_connected = [this](const common::PeerInfo& peer) {
    DSLAM_LOG(INFO, kModule) << "enode " << peer.node_id << " connected from " << peer.remote
                             << " (merge listener '" << peer.listen_address << "')";
    events_.Write("node_connected", JsonObject()
                                        .Add("node", peer.node_id)
                                        .Add("remote", peer.remote)
                                        .Add("listen_address", peer.listen_address));
    overlap_->SetNodeAddress(peer.node_id, peer.listen_address);
    input_->NodeConnected(peer.node_id);
  };
  callbacks.on_message = [this](const common::PeerInfo& peer, common::Envelope envelope) {
    input_->Submit(peer.node_id, std::move(envelope.payload));
  };
  callbacks.on_disconnected = [this](const common::PeerInfo& peer, const common::Status& why) {
    DSLAM_LOG(INFO, kModule) << "enode " << peer.node_id << " disconnected: " << why.message();
    events_.Write("node_disconnected",
                  JsonObject().Add("node", peer.node_id).Add("reason", why.message()));
    input_->NodeDisconnected(peer.node_id);
  };
  const common::Status status = server_.Start(server, std::move(callbacks));
  if (!status.ok()) {
    input_->Stop();
    overlap_->Stop();
    return status;
  }
  started_ = true;
  DSLAM_LOG(INFO, kModule) << "mnode " << options_.node_id << " listening on " << endpoint.host
                           << ":" << server_.port() << ", " << options_.threads
                           << " matching threads, merge threshold " << options_.merge_threshold
                           << ", events in " << events_path_;
  events_.Write("mnode_started", JsonObject()
                                     .Add("node", static_cast<uint32_t>(options_.node_id))
                                     .Add("listen", endpoint.host + ":" + std::to_string(server_.port())));
  return common::Status::Ok();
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
  server_.Stop();  // no more callbacks after this
  input_->Stop();
  overlap_->Stop();
  const OverlapModuleStats stats = overlap_->stats();
  DSLAM_LOG(INFO, kModule) << stats.keyframes << " keyframes matched (median " << stats.match_ms_median
                           << " ms, p95 " << stats.match_ms_p95 << " ms), " << stats.loop_closures
                           << " loop closures, " << stats.merges << " merges";
  events_.Write("mnode_stopped", JsonObject()
                                     .Add("node", static_cast<uint32_t>(options_.node_id))
                                     .Add("keyframes", static_cast<int64_t>(stats.keyframes))
                                     .Add("match_ms_median", stats.match_ms_median)
                                     .Add("match_ms_p95", stats.match_ms_p95)
                                     .Add("loop_closures", stats.loop_closures));
  DSLAM_LOG(INFO, kModule) << "stopped";
}

common::Status App::SendLoopClosure(uint32_t node, const common::LoopClosureCommand& c) {
  return server_.Send(node, c, common::Priority::kControl);
}

common::Status App::SendMerge(uint32_t node, const common::MergeCommand& c) {
  return server_.Send(node, c, common::Priority::kControl);
}

}  // namespace dslam::mnode
