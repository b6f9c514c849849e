// Shared-key handshake and per-connection caps (docs/protocol.md, "Authentication"): wrong
// keys, replayed handshakes and spoofed node ids are refused before any data reaches the
// server's callbacks; oversized frames, garbage and floods close only their own connection.
#include <gtest/gtest.h>

#include <thread>

#include "common/net/auth.h"
#include "common/net/client.h"
#include "common/net/server.h"
#include "net_test_util.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

using testing::Inbox;
using testing::RawPeer;

const std::string kKey = "0123456789abcdef-test-key";

// Bounded: 5 s.
bool Eventually(const std::function<bool()>& condition) {
  return common::testing::Eventually(condition, std::chrono::seconds(5));
}

class SecurityTest : public ::testing::Test {
 protected:
  void StartServer(const std::string& key, double rate = 0) {
    ServerOptions options;
    options.node_id = 100;
    options.connection.auth_key = key;
    options.connection.max_frame_bytes = 1 << 20;
    options.connection.handshake_timeout = std::chrono::milliseconds(2000);
    options.connection.max_messages_per_s = rate;
    options.connection.max_messages_burst = rate;
    ServerCallbacks callbacks;
    callbacks.on_connected = [this](const PeerInfo& p) { connected_.Add(p.node_id); };
    callbacks.on_message = [this](const PeerInfo& p, Envelope) { messages_.Add(p.node_id); };
    callbacks.on_disconnected = [this](const PeerInfo&, const Status& s) {
      disconnected_.Add(s.message());
    };
    ASSERT_TRUE(server_.Start(options, callbacks).ok());
  }
  ClientOptions ClientFor(uint32_t node, const std::string& key) {
    ClientOptions client;
    client.port = server_.port();
    client.node_id = node;
    client.initial_backoff = std::chrono::milliseconds(20);
    client.connection.auth_key = key;
    return client;
  }
  // Raw authenticated handshake; returns the frames the peer sent (Hello, AuthResponse).
  static std::vector<Envelope> RawAuth(RawPeer* peer, uint32_t claimed, uint32_t mac_node,
                                       const std::string& key, bool* accepted) {
    Hello hello{claimed, NodeRole::kEnode, kProtocolVersion, "", "test", RandomNonce()};
    std::vector<Envelope> sent{{kProtocolVersion, 1, claimed, hello}};
    *accepted = false;
    if (!peer->SendEnvelope(sent[0])) return sent;
    auto challenge = peer->ReadEnvelope();
    if (!challenge.ok() || !std::holds_alternative<AuthChallenge>(challenge->payload)) return sent;
    const std::string& server_nonce = std::get<AuthChallenge>(challenge->payload).nonce;
    sent.push_back({kProtocolVersion, 2, claimed,
                    AuthResponse{ClientMac(key, mac_node, NodeRole::kEnode, hello.auth_nonce,
                                           server_nonce)}});
    peer->SendEnvelope(sent[1]);
    auto reply = peer->ReadEnvelope();
    *accepted = reply.ok() && std::holds_alternative<HelloAck>(reply->payload);
    if (reply.ok() && std::holds_alternative<HelloRefuse>(reply->payload))
      refusal_ = std::get<HelloRefuse>(reply->payload);
    return sent;
  }

  static inline HelloRefuse refusal_;
  Inbox<uint32_t> connected_;
  Inbox<uint32_t> messages_;
  Inbox<std::string> disconnected_;
  Server server_;
};

TEST_F(SecurityTest, RightKeyConnectsAndDelivers) {
  StartServer(kKey);
  Client client;
  Inbox<int> up;
  ASSERT_TRUE(client.Start(ClientFor(1, kKey), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  ASSERT_TRUE(up.WaitForCount(1));
  ASSERT_TRUE(client.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
  EXPECT_TRUE(messages_.WaitForCount(1));
}

TEST_F(SecurityTest, WrongKeyIsRefusedAndNothingIsDelivered) {
  StartServer(kKey);
  Client client;
  Inbox<HelloRefuse> refused;
  ClientCallbacks callbacks;
  callbacks.on_refused = [&](const HelloRefuse& r) { refused.Add(r); };
  ASSERT_TRUE(client.Start(ClientFor(1, "another-key-of-enough-length"), callbacks).ok());
  ASSERT_TRUE(client.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
  ASSERT_TRUE(refused.WaitForCount(1));
  EXPECT_EQ(refused.Items()[0].reason, RefuseReason::kAuthFailed);
  EXPECT_NE(refused.Items()[0].detail.find("bad HMAC"), std::string::npos);
  EXPECT_TRUE(Eventually([&] { return client.failed(); }));
  EXPECT_FALSE(client.connected());
  EXPECT_TRUE(connected_.Items().empty());
  EXPECT_TRUE(messages_.Items().empty());
}

TEST_F(SecurityTest, KeylessPeerIsRefusedBeforeAnyDataFlows) {
  StartServer(kKey);
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.connected());
  Hello hello{5, NodeRole::kEnode, kProtocolVersion, "", "test", ""};
  ASSERT_TRUE(raw.SendEnvelope({kProtocolVersion, 1, 5, hello}));
  // Data right behind the hello, before any answer: must never reach on_message.
  raw.SendEnvelope({kProtocolVersion, 2, 5, testing::MakeTestPoseGraph(5, 2)});
  auto reply = raw.ReadEnvelope();
  ASSERT_TRUE(reply.ok()) << reply.message();
  ASSERT_TRUE(std::holds_alternative<HelloRefuse>(reply->payload));
  EXPECT_EQ(std::get<HelloRefuse>(reply->payload).reason, RefuseReason::kAuthFailed);
  EXPECT_TRUE(raw.WaitClosed());
  // Keyless Client: refused permanently.
  Client client;
  ASSERT_TRUE(client.Start(ClientFor(6, ""), {}).ok());
  EXPECT_TRUE(Eventually([&] { return client.failed(); }));
  EXPECT_TRUE(messages_.Items().empty());
  EXPECT_TRUE(connected_.Items().empty());
}

TEST_F(SecurityTest, ReplayedHandshakeIsRefused) {
  StartServer(kKey);
  std::vector<Envelope> recorded;
  {
    RawPeer first(server_.port());
    bool accepted = false;
    recorded = RawAuth(&first, 7, 7, kKey, &accepted);
    ASSERT_TRUE(accepted);
    ASSERT_EQ(recorded.size(), 2u);
  }
  ASSERT_TRUE(disconnected_.WaitForCount(1));  // the first link is gone: no duplicate id
  RawPeer replay(server_.port());
  ASSERT_TRUE(replay.SendEnvelope(recorded[0]));
  auto challenge = replay.ReadEnvelope();
  ASSERT_TRUE(challenge.ok());
  ASSERT_TRUE(std::holds_alternative<AuthChallenge>(challenge->payload));
  ASSERT_TRUE(replay.SendEnvelope(recorded[1]));  // answers an older challenge
  auto reply = replay.ReadEnvelope();
  ASSERT_TRUE(reply.ok());
  ASSERT_TRUE(std::holds_alternative<HelloRefuse>(reply->payload));
  EXPECT_EQ(std::get<HelloRefuse>(reply->payload).reason, RefuseReason::kAuthFailed);
  EXPECT_EQ(connected_.Items().size(), 1u);
}

TEST_F(SecurityTest, SpoofedAndDuplicateNodeIdsAreRefused) {
  StartServer(kKey);
  Client real;
  Inbox<int> up;
  ASSERT_TRUE(real.Start(ClientFor(1, kKey), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  ASSERT_TRUE(up.WaitForCount(1));
  {
    // Claims node 2 with a MAC computed for node 1 (e.g. a relayed or edited hello).
    RawPeer spoof(server_.port());
    bool accepted = true;
    RawAuth(&spoof, 2, 1, kKey, &accepted);
    EXPECT_FALSE(accepted);
    EXPECT_EQ(refusal_.reason, RefuseReason::kAuthFailed);
  }
  {
    // Claims the live node 1 with a valid MAC: refused as a duplicate.
    RawPeer twin(server_.port());
    bool accepted = true;
    RawAuth(&twin, 1, 1, kKey, &accepted);
    EXPECT_FALSE(accepted);
    EXPECT_EQ(refusal_.reason, RefuseReason::kDuplicateNodeId);
  }
  EXPECT_EQ(connected_.Items().size(), 1u);
  EXPECT_TRUE(real.connected());
}

TEST_F(SecurityTest, KeyedClientLeavesAKeylessServer) {
  StartServer("");
  Client client;
  Inbox<int> up;
  ASSERT_TRUE(client.Start(ClientFor(1, kKey), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  EXPECT_TRUE(Eventually([&] { return client.failed(); }));
  EXPECT_TRUE(up.Items().empty());
  EXPECT_FALSE(client.connected());
}

TEST_F(SecurityTest, OversizedFrameAndGarbageAreRefusedServerKeepsServing) {
  StartServer(kKey);
  Client good;
  Inbox<int> up;
  ASSERT_TRUE(good.Start(ClientFor(1, kKey), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  ASSERT_TRUE(up.WaitForCount(1));
  {
    RawPeer big(server_.port());  // 512 KiB announced before the handshake (cap 64 KiB)
    big.SendBytes(std::string("\x00\x08\x00\x00", 4) + std::string(1000, 'a'));
    EXPECT_TRUE(big.WaitClosed());
  }
  {
    RawPeer huge(server_.port());  // over max_frame_bytes
    huge.SendBytes(std::string("\x7f\x00\x00\x00", 4));
    EXPECT_TRUE(huge.WaitClosed());
  }
  {
    RawPeer junk(server_.port());
    junk.SendBytes(std::string("\x00\x00\x00\x10", 4) + std::string(16, '\xee'));
    EXPECT_TRUE(junk.WaitClosed());
  }
  ASSERT_TRUE(good.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
  EXPECT_TRUE(messages_.WaitForCount(1));
  EXPECT_TRUE(good.connected());
  EXPECT_EQ(up.Items().size(), 1u);
  EXPECT_EQ(connected_.Items().size(), 1u);
}

TEST_F(SecurityTest, MessageRateCapTrips) {
  StartServer("", /*rate=*/20);
  RawPeer flood(server_.port());
  ASSERT_TRUE(flood.Handshake(9));
  std::string burst;
  for (int i = 0; i < 200; ++i) {
    auto bytes = Encode(Envelope{kProtocolVersion, 10 + static_cast<uint64_t>(i), 9, Heartbeat{1}});
    burst += EncodeFrame(*bytes);
  }
  flood.SendBytes(burst);
  EXPECT_TRUE(flood.WaitClosed());
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("rate limit"), std::string::npos)
      << disconnected_.Items()[0];
}

}  // namespace
}  // namespace dslam::common
