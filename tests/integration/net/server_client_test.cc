// Server + Client over loopback: handshake, refusals, many clients, reconnects.
#include <gtest/gtest.h>

#include <map>
#include <memory>

#include "common/net/client.h"
#include "common/net/mnode_link.h"
#include "common/net/server.h"
#include "net_test_util.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

using testing::Inbox;

ConnectionOptions FastOptions() {
  ConnectionOptions o;
  o.heartbeat_interval = std::chrono::milliseconds(50);
  o.timeout = std::chrono::milliseconds(2000);
  o.handshake_timeout = std::chrono::milliseconds(2000);
  return o;
}

// Inboxes first: they must outlive the server, whose io threads write to them.
struct TestServer {
  Inbox<PeerInfo> connected;
  Inbox<std::pair<uint32_t, Envelope>> messages;
  Inbox<std::pair<uint32_t, std::string>> disconnected;
  Server server;

  Status Start(uint16_t port = 0) {
    ServerOptions options;
    options.port = port;
    options.node_id = 100;
    options.io_threads = 2;
    options.connection = FastOptions();
    ServerCallbacks callbacks;
    callbacks.on_connected = [this](const PeerInfo& p) { connected.Add(p); };
    callbacks.on_message = [this](const PeerInfo& p, Envelope e) {
      messages.Add({p.node_id, std::move(e)});
    };
    callbacks.on_disconnected = [this](const PeerInfo& p, const Status& s) {
      disconnected.Add({p.node_id, s.message()});
    };
    return server.Start(options, std::move(callbacks));
  }
};

struct TestClient {
  Inbox<HelloAck> connected;
  Inbox<Envelope> messages;
  Inbox<HelloRefuse> refused;
  Inbox<std::string> disconnected;
  Client client;

  Status Start(uint16_t port, uint32_t node, uint32_t version = kProtocolVersion) {
    ClientOptions options;
    options.port = port;
    options.node_id = node;
    options.listen_address = "127.0.0.1:" + std::to_string(7000 + node);
    options.initial_backoff = std::chrono::milliseconds(20);
    options.max_backoff = std::chrono::milliseconds(200);
    options.protocol_version = version;
    options.connection = FastOptions();
    ClientCallbacks callbacks;
    callbacks.on_connected = [this](const HelloAck& a) { connected.Add(a); };
    callbacks.on_message = [this](Envelope e) { messages.Add(std::move(e)); };
    callbacks.on_refused = [this](const HelloRefuse& r) { refused.Add(r); };
    callbacks.on_disconnected = [this](const Status& s) { disconnected.Add(s.message()); };
    return client.Start(options, std::move(callbacks));
  }
};

TEST(ServerClient, HandshakeThenMessagesBothWays) {
  TestServer s;
  ASSERT_TRUE(s.Start().ok());
  ASSERT_NE(s.server.port(), 0);
  TestClient c;
  ASSERT_TRUE(c.Start(s.server.port(), 3).ok());
  ASSERT_TRUE(c.connected.WaitForCount(1));
  EXPECT_EQ(c.connected.Items()[0].node_id, 100u);
  ASSERT_TRUE(s.connected.WaitForCount(1));
  const PeerInfo peer = s.connected.Items()[0];
  EXPECT_EQ(peer.node_id, 3u);
  EXPECT_EQ(peer.role, NodeRole::kEnode);
  EXPECT_EQ(peer.listen_address, "127.0.0.1:7003");

  const Keyframe kf = testing::MakeTestKeyframe(3, 1, 320, 240, 50);
  ASSERT_TRUE(c.client.Send(kf, Priority::kBulk).ok());
  ASSERT_TRUE(c.client.Send(testing::MakeTestPoseGraph(3, 4), Priority::kBulk).ok());
  ASSERT_TRUE(s.messages.WaitForCount(2));
  const auto got = s.messages.Items();
  EXPECT_EQ(got[0].first, 3u);
  ASSERT_TRUE(std::holds_alternative<Keyframe>(got[0].second.payload));
  EXPECT_EQ(std::get<Keyframe>(got[0].second.payload).id, kf.id);
  EXPECT_TRUE(std::holds_alternative<PoseGraph>(got[1].second.payload));
  EXPECT_GT(got[1].second.sequence, got[0].second.sequence);

  ASSERT_TRUE(s.server.Send(3, testing::MakeTestLoopClosure(3), Priority::kControl).ok());
  ASSERT_TRUE(c.messages.WaitForCount(1));
  EXPECT_TRUE(std::holds_alternative<LoopClosureCommand>(c.messages.Items()[0].payload));
  EXPECT_FALSE(s.server.Send(9, testing::MakeTestLoopClosure(9), Priority::kControl).ok());
}

TEST(ServerClient, WrongProtocolVersionIsRefusedPermanently) {
  TestServer s;
  ASSERT_TRUE(s.Start().ok());
  TestClient c;
  ASSERT_TRUE(c.Start(s.server.port(), 3, kProtocolVersion + 1).ok());
  ASSERT_TRUE(c.refused.WaitForCount(1));
  EXPECT_EQ(c.refused.Items()[0].reason, RefuseReason::kProtocolVersion);
  EXPECT_TRUE(c.client.failed());
  EXPECT_FALSE(c.client.connected());
  EXPECT_TRUE(s.server.Peers().empty());
  EXPECT_TRUE(s.connected.Items().empty());
}

TEST(ServerClient, DuplicateNodeIdIsRefused) {
  TestServer s;
  ASSERT_TRUE(s.Start().ok());
  TestClient first, second;
  ASSERT_TRUE(first.Start(s.server.port(), 5).ok());
  ASSERT_TRUE(first.connected.WaitForCount(1));
  ASSERT_TRUE(second.Start(s.server.port(), 5).ok());
  ASSERT_TRUE(second.refused.WaitForCount(1));
  EXPECT_EQ(second.refused.Items()[0].reason, RefuseReason::kDuplicateNodeId);
  EXPECT_FALSE(second.client.failed());  // transient: it keeps retrying
  EXPECT_EQ(s.server.Peers().size(), 1u);
  EXPECT_TRUE(first.client.connected());
  second.client.Stop();
}

TEST(ServerClient, InvalidNodeIdIsRefused) {
  TestServer s;
  ASSERT_TRUE(s.Start().ok());
  testing::RawPeer raw(s.server.port());
  ASSERT_TRUE(raw.connected());
  Hello hello;
  hello.node_id = 0;
  ASSERT_TRUE(raw.SendEnvelope({kProtocolVersion, 1, 0, hello}));
  auto reply = raw.ReadEnvelope();
  ASSERT_TRUE(reply.ok()) << reply.message();
  ASSERT_TRUE(std::holds_alternative<HelloRefuse>(reply->payload));
  EXPECT_EQ(std::get<HelloRefuse>(reply->payload).reason, RefuseReason::kInvalidNodeId);
  EXPECT_TRUE(raw.WaitClosed());
}

TEST(ServerClient, TwentyClientsAtOnce) {
  TestServer s;
  ASSERT_TRUE(s.Start().ok());
  constexpr int kClients = 20, kEach = 5;
  std::vector<std::unique_ptr<TestClient>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(std::make_unique<TestClient>());
    ASSERT_TRUE(clients.back()->Start(s.server.port(), 1 + i).ok());
  }
  for (int k = 0; k < kEach; ++k)
    for (int i = 0; i < kClients; ++i) {
      const Keyframe kf = testing::MakeTestKeyframe(1 + i, k, 64, 48, 5);
      ASSERT_TRUE(clients[i]->client.Send(kf, Priority::kBulk).ok());
    }
  ASSERT_TRUE(s.messages.WaitForCount(kClients * kEach));
  std::map<uint32_t, std::vector<uint32_t>> per_node;
  for (const auto& [node, e] : s.messages.Items()) {
    ASSERT_TRUE(std::holds_alternative<Keyframe>(e.payload));
    const Keyframe& kf = std::get<Keyframe>(e.payload);
    EXPECT_EQ(kf.id.node, node);  // arrived on its own node's link
    per_node[node].push_back(kf.id.local);
  }
  ASSERT_EQ(per_node.size(), static_cast<size_t>(kClients));
  for (const auto& [node, locals] : per_node)
    EXPECT_EQ(locals, (std::vector<uint32_t>{0, 1, 2, 3, 4})) << "node " << node;
  EXPECT_EQ(s.server.Peers().size(), static_cast<size_t>(kClients));
  for (int i = 0; i < kClients; ++i)
    ASSERT_TRUE(s.server.Send(1 + i, testing::MakeTestMerge(50), Priority::kControl).ok());
  for (auto& c : clients) EXPECT_TRUE(c->messages.WaitForCount(1));
}

TEST(ServerClient, ClientReconnectsAfterServerRestart) {
  auto s = std::make_unique<TestServer>();
  ASSERT_TRUE(s->Start().ok());
  const uint16_t port = s->server.port();
  TestClient c;
  ASSERT_TRUE(c.Start(port, 7).ok());
  ASSERT_TRUE(c.connected.WaitForCount(1));
  s->server.Stop();
  ASSERT_TRUE(c.disconnected.WaitForCount(1));
  EXPECT_FALSE(c.client.connected());
  s = std::make_unique<TestServer>();
  ASSERT_TRUE(s->Start(port).ok());
  ASSERT_TRUE(c.connected.WaitForCount(2));
  ASSERT_TRUE(s->connected.WaitForCount(1));
  ASSERT_TRUE(c.client.Send(testing::MakeTestPoseGraph(7, 3), Priority::kBulk).ok());
  ASSERT_TRUE(s->messages.WaitForCount(1));
  EXPECT_EQ(s->messages.Items()[0].first, 7u);
}

TEST(MnodeLink, DeliversKeyframesAndCommandsAndReconnects) {
  auto s = std::make_unique<TestServer>();
  ASSERT_TRUE(s->Start().ok());
  const uint16_t port = s->server.port();
  Inbox<LoopClosureCommand> loops;
  Inbox<MergeCommand> merges;
  Inbox<bool> states;
  MnodeLink link;  // after the inboxes: stopped before they go
  MnodeLink::Handlers handlers;
  handlers.on_loop_closure = [&](LoopClosureCommand c) { loops.Add(c); };
  handlers.on_merge = [&](MergeCommand m) { merges.Add(m); };
  handlers.on_link_state = [&](bool up) { states.Add(up); };
  MnodeLinkOptions options;
  options.connection = FastOptions();
  options.initial_backoff = std::chrono::milliseconds(20);
  ASSERT_TRUE(link.Start("127.0.0.1", port, 2, "127.0.0.1:6002", handlers, options).ok());
  ASSERT_TRUE(states.WaitForCount(1));
  EXPECT_TRUE(link.SendKeyframe(testing::MakeTestKeyframe(2, 0, 160, 120, 10)));
  EXPECT_TRUE(link.SendPoseGraph(testing::MakeTestPoseGraph(2, 1)));
  ASSERT_TRUE(s->messages.WaitForCount(2));
  ASSERT_TRUE(s->server.Send(2, testing::MakeTestLoopClosure(2), Priority::kControl).ok());
  ASSERT_TRUE(s->server.Send(2, testing::MakeTestMerge(3), Priority::kControl).ok());
  ASSERT_TRUE(loops.WaitForCount(1));
  ASSERT_TRUE(merges.WaitForCount(1));
  EXPECT_EQ(merges.Items()[0].peer_node, 3u);

  s->server.Stop();
  ASSERT_TRUE(states.WaitForCount(2));
  EXPECT_FALSE(states.Items()[1]);
  // Queued while the mnode is down, delivered after it comes back.
  EXPECT_TRUE(link.SendKeyframe(testing::MakeTestKeyframe(2, 1, 160, 120, 10)));
  s = std::make_unique<TestServer>();
  ASSERT_TRUE(s->Start(port).ok());
  ASSERT_TRUE(s->messages.WaitForCount(1));
  EXPECT_EQ(std::get<Keyframe>(s->messages.Items()[0].second.payload).id.local, 1u);
  EXPECT_GE(link.stats().bytes_sent.load(), 1000u);
}

TEST(MnodeLink, DropsKeyframesWhenTheQueueIsFullAndSaysSo) {
  MnodeLink link;
  MnodeLinkOptions options;
  options.max_queued_keyframes = 2;
  // Nobody listens on port 1: everything stays queued.
  ASSERT_TRUE(link.Start("127.0.0.1", 1, 2, "", {}, options).ok());
  const Keyframe kf = testing::MakeTestKeyframe(2, 0, 32, 24, 0, DescriptorType::kNone);
  EXPECT_TRUE(link.SendKeyframe(kf));
  EXPECT_TRUE(link.SendKeyframe(kf));
  EXPECT_FALSE(link.SendKeyframe(kf));
  EXPECT_EQ(link.stats().bulk_dropped.load(), 1u);
  EXPECT_TRUE(link.SendPoseGraph(testing::MakeTestPoseGraph(2, 1)) == false);  // also bulk
  link.Stop();
}

}  // namespace
}  // namespace dslam::common
