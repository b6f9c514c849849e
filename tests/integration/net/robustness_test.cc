// Bad peers close only their own connection; the server carries on.
#include <gtest/gtest.h>

#include <random>

#include "common/net/client.h"
#include "common/net/server.h"
#include "net_test_util.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

using testing::Inbox;
using testing::RawPeer;

class RobustnessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ServerOptions options;
    options.node_id = 100;
    options.connection.heartbeat_interval = std::chrono::milliseconds(50);
    options.connection.timeout = std::chrono::milliseconds(500);
    options.connection.handshake_timeout = std::chrono::milliseconds(500);
    options.connection.max_frame_bytes = 1 << 20;
    ServerCallbacks callbacks;
    callbacks.on_connected = [this](const PeerInfo& p) { connected_.Add(p.node_id); };
    callbacks.on_message = [this](const PeerInfo& p, Envelope) { messages_.Add(p.node_id); };
    callbacks.on_disconnected = [this](const PeerInfo& p, const Status& s) {
      disconnected_.Add(s.message());
    };
    ASSERT_TRUE(server_.Start(options, callbacks).ok());
    // A well-behaved client that must survive everything below.
    ClientOptions client;
    client.port = server_.port();
    client.node_id = 1;
    client.connection = options.connection;
    Inbox<int>* up = &client_up_;
    ASSERT_TRUE(good_.Start(client, {[up](const HelloAck&) { up->Add(1); }, {}, {}, {}}).ok());
    ASSERT_TRUE(client_up_.WaitForCount(1));
  }

  // The good client still gets messages through.
  void ExpectServerStillWorks() {
    const size_t before = messages_.Items().size();
    ASSERT_TRUE(good_.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
    EXPECT_TRUE(messages_.WaitForCount(before + 1));
    EXPECT_TRUE(good_.connected());
    EXPECT_EQ(client_up_.Items().size(), 1u);  // never reconnected
  }

  Inbox<int> client_up_;
  Inbox<uint32_t> connected_;
  Inbox<uint32_t> messages_;
  Inbox<std::string> disconnected_;
  Server server_;  // after the inboxes it writes to
  Client good_;
};

TEST_F(RobustnessTest, RandomBytesCloseTheConnection) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    RawPeer raw(server_.port());
    ASSERT_TRUE(raw.connected());
    std::string junk(4096, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    raw.SendBytes(junk);
    EXPECT_TRUE(raw.WaitClosed()) << "trial " << trial;
  }
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, HugeLengthPrefixClosesTheConnection) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.SendBytes(std::string("\xff\xff\xff\xff", 4)));
  EXPECT_TRUE(raw.WaitClosed());
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, OversizedFrameAfterHandshakeClosesWithReason) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.Handshake(9));
  ASSERT_TRUE(connected_.WaitForCount(2));
  std::string header;
  AppendFrameHeader((1 << 20) + 1, &header);
  ASSERT_TRUE(raw.SendBytes(header));
  EXPECT_TRUE(raw.WaitClosed());
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("exceeds the maximum"), std::string::npos)
      << disconnected_.Items()[0];
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, ValidFrameWithGarbagePayloadClosesWithReason) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.Handshake(9));
  ASSERT_TRUE(raw.SendBytes(EncodeFrame("\x0a\xff\xff\xff\xff garbage")));
  EXPECT_TRUE(raw.WaitClosed());
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("malformed message"), std::string::npos)
      << disconnected_.Items()[0];
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, PeerVanishingMidFrame) {
  {
    RawPeer raw(server_.port());
    ASSERT_TRUE(raw.Handshake(9));
    auto bytes = Encode(Envelope{kProtocolVersion, 2, 9, testing::MakeTestKeyframe(9, 0, 160, 120, 20)});
    ASSERT_TRUE(bytes.ok());
    const std::string frame = EncodeFrame(*bytes);
    ASSERT_TRUE(raw.SendBytes(frame.substr(0, frame.size() / 2)));
  }  // socket closed here
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("mid-frame"), std::string::npos)
      << disconnected_.Items()[0];
  EXPECT_EQ(messages_.Items().size(), 0u);
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, MessageBeforeHelloIsRejected) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.SendEnvelope({kProtocolVersion, 1, 9, testing::MakeTestPoseGraph(9, 1)}));
  EXPECT_TRUE(raw.WaitClosed());
  EXPECT_TRUE(messages_.Items().empty());
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, SpoofedSenderIsRejected) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.Handshake(9));
  ASSERT_TRUE(raw.SendEnvelope({kProtocolVersion, 2, 1, testing::MakeTestPoseGraph(1, 1)}));
  EXPECT_TRUE(raw.WaitClosed());
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("on the link of node 9"), std::string::npos);
  ExpectServerStillWorks();
}

TEST_F(RobustnessTest, SilentPeerTimesOut) {
  RawPeer raw(server_.port());
  ASSERT_TRUE(raw.Handshake(9));
  // No heartbeats from us: the server must drop the link after its 500 ms timeout.
  EXPECT_TRUE(raw.WaitClosed());
  ASSERT_TRUE(disconnected_.WaitForCount(1));
  EXPECT_NE(disconnected_.Items()[0].find("heartbeat timeout"), std::string::npos)
      << disconnected_.Items()[0];
  ExpectServerStillWorks();  // the good client sends heartbeats and stays
}

TEST_F(RobustnessTest, NoHelloTimesOut) {
  RawPeer raw(server_.port());
  EXPECT_TRUE(raw.WaitClosed());
  ExpectServerStillWorks();
}

}  // namespace
}  // namespace dslam::common
