// The mnode daemon: accepts enodes, receives their keyframes and pose graphs (input module),
// records life-cycle events in DIR/events.jsonl, and sends commands (CommandChannel).
// Wiring of the modules happens here and only here.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/tls.h"
#include "common/net/server.h"
#include "mnode/command_channel.h"
#include "mnode/commands/event_log.h"
#include "mnode/http/web_server.h"
#include "mnode/input/input_module.h"
#include "mnode/input/keyframe_store.h"
#include "mnode/overlap_module.h"
#include "mnode/state/state_store.h"
#include "mnode/status/status_report.h"

namespace dslam::mnode {

struct AppOptions {
  std::string listen = "0.0.0.0:5555";
  int threads = 2;            // overlap-detection workers (M), used by later modules
  int io_threads = 2;
  int merge_threshold = 120;  // fusion-graph edge weight that triggers a merge
  // Overlaps of the nodes' first keyframes alone merge past this many times the threshold
  // (FusionGraphOptions::young_fallback_factor).
  double young_fallback = mnode::FusionGraphOptions().young_fallback_factor;
  bool edges_after_merge = true;  // FusionGraphOptions::edges_after_merge
  bool ray_refit = true;          // FusionGraphOptions::ray_refit
  // Overlap queries waiting per node before the oldest is shed (OverlapModuleOptions).
  int pending_queries = 8;
  // And a query that waited longer than this is shed (0 = no age limit).
  double max_query_wait_ms = 0;
  // Best-matching keyframes verified by RANSAC per database (OverlapDetectorOptions).
  int candidates_per_database = OverlapDetectorOptions().candidates_per_database;
  std::string out_dir = "mnode_out";
  int node_id = 1000;
  // "" = nothing persisted. Otherwise keyframes, pose graphs and decisions survive a restart
  // (mnode/state/state_store.h).
  std::string state_dir;
  // "" = unauthenticated handshake (trusted networks only); else the shared key's file.
  std::string key_file;
  // TLS (docs/faults.md, "TLS"): none = plain TCP; else cert_file + key_file (presented to
  // enodes), and with ca_file enodes must present a certificate signed by it.
  common::TlsOptions tls;
  // Per-connection cap on received messages (token bucket, burst = 2 s); 0 = off. Overrides
  // connection.max_messages_per_s when > 0.
  double max_messages_per_s = 2000;
  common::ConnectionOptions connection;
  // Live status (mnode/status/): JSON rewritten every second to this file ("" = none), and
  // redrawn on stdout when `status_terminal` (main sets it when stdout is a terminal).
  std::string status_file;
  bool status_terminal = false;
  // Live web view (mnode/http/, docs/viewer.md): "" = off, else HOST:PORT to serve it on
  // (port 0: any free port). With key_file set the browser must show WebToken(key).
  std::string http;

  common::Status Check() const;
};

class App : public CommandChannel {
 public:
  explicit App(AppOptions options) : options_(std::move(options)) {}
  ~App() override { Stop(); }

  // Sinks get every keyframe/pose graph; add before Start. Not owned.
  void AddSink(KeyframeSink* sink) { sinks_.push_back(sink); }
  common::Status Start();
  // Blocks SIGINT/SIGTERM, starts, waits for one of them, stops. Call from main().
  common::Status Run();
  void Stop();

  uint16_t port() const { return server_.port(); }
  const KeyframeStore& store() const { return store_; }
  const std::string& events_path() const { return events_path_; }
  // Matching timings and decisions so far (nullptr before Start).
  const OverlapModule* overlap() const { return overlap_.get(); }
  // Keyframes reloaded from --state-dir by the last Start.
  size_t restored_keyframes() const { return restored_keyframes_; }
  size_t restored_overlaps() const { return restored_overlaps_; }
  // What --status-file holds: nodes, keyframes, fusion-graph edges, commands, traffic.
  MnodeStatus CurrentStatus() const;
  // What the web view shows: the status, every keyframe's position, the merges (any thread).
  MnodeView CurrentView() const;
  // Where the web view listens ("" without --http), e.g. "127.0.0.1:8080".
  std::string http_address() const;

  common::Status SendLoopClosure(uint32_t node, const common::LoopClosureCommand& c) override;
  common::Status SendMerge(uint32_t node, const common::MergeCommand& c) override;
  common::Status RecordMerge(uint32_t node_a, const common::MergeCommand& to_a, uint32_t node_b,
                             const common::MergeCommand& to_b) override;

 private:
  const AppOptions options_;
  std::vector<KeyframeSink*> sinks_;
  EventLog events_;
  std::string events_path_;
  KeyframeStore store_;
  std::unique_ptr<OverlapModule> overlap_;
  std::unique_ptr<InputModule> input_;
  common::Status RestoreState(OverlapModule* overlap);
  void OnData(const common::PeerInfo& peer, common::Envelope envelope);

  std::unique_ptr<StateStore> state_;  // with --state-dir
  size_t restored_keyframes_ = 0;
  size_t restored_overlaps_ = 0;
  std::mutex overload_mutex_;
  std::set<uint32_t> overloaded_;  // guarded by overload_mutex_: links being closed
  common::Server server_;
  bool started_ = false;
  std::chrono::steady_clock::time_point started_at_;
  struct Traffic {
    uint64_t session = 0;
    uint64_t bytes = 0, messages = 0;            // of that session, last seen
    uint64_t past_bytes = 0, past_messages = 0;  // of the node's earlier sessions
  };
  mutable std::mutex traffic_mutex_;
  mutable std::map<uint32_t, Traffic> traffic_;  // guarded by traffic_mutex_
  StatusReporter status_;
  mutable std::mutex merges_mutex_;
  std::vector<ViewMerge> merges_;  // guarded by merges_mutex_: one per pair, from SendMerge
  WebServer web_;
  std::string http_host_;
};

}  // namespace dslam::mnode
