// The mnode's web view server (docs/viewer.md, "mnode web view"): HTTP and WebSocket on one
// port (Boost.Beast), one io thread of its own. Every period it takes a view from `collect`
// (snapshots: the callback only copies shared pointers and counters under the modules' short
// locks, never across I/O), lays it out as JSON (ViewJson) and pushes it to every open
// WebSocket; a slow browser only ever gets the newest state, nothing queues up behind it.
//   GET /            the page (mnode/http/web_page.h)
//   GET /state.json  the latest state
//   GET /ws          WebSocket: the state as a text message after every period
// With a token set (from --key-file), nothing but the token page is served until the browser
// shows it: once as /?token=T, then in a cookie (HttpOnly, SameSite=Strict).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/core/status.h"
#include "mnode/http/view_state.h"

namespace dslam::mnode {

struct WebServerOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;  // 0 = any free port (see port())
  std::string token;  // "" = no check
  double period_s = 0.5;
  std::string events_path;  // events.jsonl, followed for the event log ("" = none)
  size_t events_kept = 200;
  std::string final_page;  // written by Stop: the page with the final state ("" = none)
  int max_connections = 64;
};

// The token a browser must show when the mnode runs with a shared key: derived from the key
// (HMAC-SHA256 over a fixed label, hex), so the key itself never travels to a browser.
std::string WebToken(const std::string& key);

class WebServer {
 public:
  using Collect = std::function<MnodeView()>;
  WebServer();
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  // Binds, takes the first view and starts the io thread.
  common::Status Start(WebServerOptions options, Collect collect);
  // Closes every connection, joins, takes one last view and writes final_page.
  void Stop();
  uint16_t port() const { return port_.load(); }  // 0 when not serving (any thread)
  // The latest state's JSON (any thread).
  std::string LastState() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<uint16_t> port_{0};  // set before the io thread starts
};

}  // namespace dslam::mnode
