// mnode: the monitoring node of dslam (docs/protocol.md, DESIGN.md).
#include <unistd.h>

#include <iostream>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/net/auth.h"
#include "mnode/app.h"

int main(int argc, char** argv) {
  using dslam::common::FlagParser;
  dslam::mnode::AppOptions options;
  FlagParser flags("mnode",
                   "Monitoring node: accepts enodes, receives their keyframes and pose graphs,\n"
                   "detects map overlaps and orders merges. Stops cleanly on SIGINT/SIGTERM.");
  flags.Add("listen", &options.listen, "HOST:PORT to accept enodes on (port 0: any free port)");
  flags.Add("threads", &options.threads, "overlap-detection worker threads (M)");
  flags.Add("merge-threshold", &options.merge_threshold,
            "fusion-graph edge weight (matched features) that triggers a merge");
  flags.Add("young-fallback", &options.young_fallback,
            "overlaps that involve only the nodes' first keyframes (least refined depth) merge "
            "once the edge weight passes this many times --merge-threshold");
  bool decide_once = false;
  flags.AddSwitch("no-edges-after-merge", &decide_once,
                  "a merge is decided once: later verified keyframe pairs between merged maps are "
                  "not sent to the nodes as edges of their joined graphs");
  bool no_ray_refit = false;
  flags.AddSwitch("no-ray-refit", &no_ray_refit,
                  "fit the maps' transform on the pooled 3D points alone, without refining it "
                  "with each point's depth and bearing uncertainty (docs/merge.md)");
  flags.Add("pending-queries", &options.pending_queries,
            "overlap queries waiting per enode; when more arrive the oldest is shed (its "
            "keyframe joins the database unmatched, logged and counted in the status); 0 = "
            "unbounded");
  flags.Add("max-query-wait-ms", &options.max_query_wait_ms,
            "an overlap query that waited longer than this for its turn is shed alike (its "
            "decision would be stale); 0 = no age limit");
  flags.Add("candidates-per-database", &options.candidates_per_database,
            "best-matching keyframes of each database verified by RANSAC per query");
  flags.Add("out", &options.out_dir, "output directory (events.jsonl, ...)");
  flags.Add("node-id", &options.node_id, "this node's id (1..65535)");
  flags.Add("io-threads", &options.io_threads, "network threads");
  flags.Add("state-dir", &options.state_dir,
            "persist keyframes, pose graphs and decisions here and reload them on start");
  flags.Add("key-file", &options.key_file,
            "shared key file: enodes must prove it (HMAC-SHA256 challenge-response); without "
            "it the handshake is unauthenticated (trusted networks only)");
  flags.Add("tls-cert", &options.tls.cert_file,
            "TLS (with --tls-key; docs/faults.md): this node's certificate, PEM; enodes must "
            "then connect over TLS and check it against their --tls-ca");
  flags.Add("tls-key", &options.tls.key_file,
            "TLS: the private key of --tls-cert (PEM, unencrypted)");
  flags.Add("tls-ca", &options.tls.ca_file,
            "TLS: enodes must also present a certificate signed by this CA (PEM; mutual TLS)");
  flags.Add("max-msg-rate", &options.max_messages_per_s,
            "messages per second one enode may send (token bucket); 0 = unlimited");
  flags.Add("status-file", &options.status_file,
            "write the live status (nodes, keyframes, fusion-graph edges c_ij, merges, loop "
            "closures, bytes received) as JSON to this file, rewritten every second");
  flags.Add("http", &options.http,
            "serve the live web view (nodes, fusion graph, merged maps from above, event log) on "
            "HOST:PORT, e.g. 127.0.0.1:8080; bind 0.0.0.0 only on a trusted network or with "
            "--key-file (the page then asks for the token of --web-token)");
  bool web_token = false;
  flags.AddSwitch("web-token", &web_token,
                  "print the token the web view asks for (derived from --key-file) and exit");
  bool no_status = false;
  flags.AddSwitch("no-status", &no_status,
                  "do not redraw the live status on stdout (shown by default when stdout is a "
                  "terminal)");
  const dslam::common::Status parsed = flags.Parse(argc, argv);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!parsed.ok()) {
    std::cerr << "mnode: " << parsed.message() << "\n\n" << flags.Help();
    return 2;
  }
  options.edges_after_merge = !decide_once;
  options.ray_refit = !no_ray_refit;
  if (web_token) {
    auto key = dslam::common::LoadKeyFile(options.key_file);
    if (options.key_file.empty() || !key.ok()) {
      std::cerr << "mnode: --web-token needs a readable --key-file\n";
      return 2;
    }
    std::cout << dslam::mnode::WebToken(*key) << "\n";
    return 0;
  }
  if (const auto check = options.Check(); !check.ok()) {
    std::cerr << "mnode: " << check.message() << "\n";
    return 2;
  }
  options.status_terminal = !no_status && isatty(STDOUT_FILENO);
  dslam::common::InitLogging(argv[0]);
  dslam::common::SetLogNodeId(options.node_id);
  dslam::mnode::App app(options);
  const dslam::common::Status status = app.Run();
  if (!status.ok()) {
    DSLAM_LOG(ERROR, "app") << status.message();
    return 1;
  }
  return 0;
}
