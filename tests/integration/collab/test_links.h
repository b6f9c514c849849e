// Test-side ends of a collaboration hub's links: a stand-in mnode that learns the hub's merge
// listener and orders merges, and peer enodes (common::Client) that record what the hub
// sends them. Everything observed sits behind one lock with a condition variable.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/net/client.h"
#include "common/net/server.h"

namespace dslam::enode::testing {

// What a test-side end has seen of its link.
struct Observed {
  std::mutex mutex;
  std::condition_variable cv;
  bool connected = false;
  std::optional<std::string> disconnected;  // the first reason
  std::vector<common::Message> messages;    // data messages received, in order
  std::string listen_address;               // at the mnode: the hub's merge listener

  template <typename F>
  void Update(F f) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      f();
    }
    cv.notify_all();
  }
  // Waits up to 30 s for `p` (called under the lock).
  template <typename P>
  bool WaitFor(P p) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_until(lock, std::chrono::steady_clock::now() + std::chrono::seconds(30), p);
  }
  // Messages of type T received so far (under the lock).
  template <typename T>
  std::vector<T> All() const {
    std::vector<T> out;
    for (const common::Message& m : messages)
      if (const T* t = std::get_if<T>(&m)) out.push_back(*t);
    return out;
  }
};

// A stand-in mnode (node 1000) for one hub.
class StandInMnode {
 public:
  StandInMnode() {
    common::ServerCallbacks callbacks;
    callbacks.on_connected = [this](const common::PeerInfo& p) {
      seen_.Update([&] { seen_.listen_address = p.listen_address; });
    };
    callbacks.on_message = [](const common::PeerInfo&, common::Envelope) {};
    common::ServerOptions options;
    options.node_id = 1000;
    CHECK(server_.Start(options, std::move(callbacks)).ok());
  }
  ~StandInMnode() { server_.Stop(); }
  std::string address() const { return "127.0.0.1:" + std::to_string(server_.port()); }
  // The hub's merge listener, once the hub has connected.
  std::string WaitForListener() {
    CHECK(seen_.WaitFor([&] { return !seen_.listen_address.empty(); }));
    return seen_.listen_address;
  }
  // Orders `node` to merge with `peer`, which connects to it (no map sent first).
  common::Status OrderMerge(uint32_t node, uint32_t peer) {
    common::MergeCommand merge;
    merge.peer_node = peer;
    merge.peer_address = "127.0.0.1:1";  // never dialled: the peer connects
    return server_.Send(node, merge, common::Priority::kControl);
  }
  bool Connected(uint32_t node) const {
    for (const common::PeerInfo& p : server_.Peers())
      if (p.node_id == node) return true;
    return false;
  }

 private:
  common::Server server_;
  Observed seen_;
};

// A peer enode `id` connected to the hub's merge listener at `address`.
inline std::unique_ptr<common::Client> ConnectPeer(uint32_t id, const std::string& address,
                                                   Observed* seen) {
  auto client = std::make_unique<common::Client>();
  common::ClientOptions o;
  const size_t colon = address.rfind(':');
  o.host = address.substr(0, colon);
  o.port = static_cast<uint16_t>(std::stoi(address.substr(colon + 1)));
  o.node_id = id;
  o.role = common::NodeRole::kEnode;
  o.listen_address = "127.0.0.1:1";
  common::ClientCallbacks callbacks;
  callbacks.on_connected = [seen](const common::HelloAck&) {
    seen->Update([&] { seen->connected = true; });
  };
  callbacks.on_disconnected = [seen](const common::Status& why) {
    seen->Update([&] {
      seen->connected = false;
      if (!seen->disconnected) seen->disconnected = why.message();
    });
  };
  callbacks.on_message = [seen](common::Envelope e) {
    seen->Update([&] { seen->messages.push_back(std::move(e.payload)); });
  };
  CHECK(client->Start(o, std::move(callbacks)).ok());
  return client;
}

}  // namespace dslam::enode::testing
