// Optional TLS for the links (docs/faults.md, "TLS"): certificates are made in the test with
// the OpenSSL C API. A TLS client and server exchange envelopes both ways, unreadable to an
// eavesdropper, with the shared-key handshake on top; a plain peer against a TLS peer, a
// server certificate from another CA, a missing or untrusted client certificate (mutual TLS)
// and a certificate for another host are refused with a log line that says why, and the
// server keeps serving; bad certificate/key files are refused at load time with the file's
// name and the problem.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <thread>

#include <glog/logging.h>

#include "common/net/auth.h"
#include "common/net/client.h"
#include "common/net/server.h"
#include "common/net/tls.h"
#include "fault_proxy.h"
#include "net_test_util.h"
#include "test_certificates.h"
#include "test_messages.h"

namespace dslam::common {
namespace {

using testing::Inbox;
using testing::LeafFiles;
using testing::LeafSpec;
using testing::RawPeer;
using testing::TestCertificates;

const std::string kKey = "0123456789abcdef-test-key";
const std::string kHelloMarker = "plaintext-marker.example:7001";
const std::string kCommandMarker = "secret-peer-address.example:7002";

// Bounded: 5 s.
bool Eventually(const std::function<bool()>& condition) {
  return common::testing::Eventually(condition, std::chrono::seconds(5));
}

// Every glog line of the process while it lives, to check what the log says.
class LogCapture : public google::LogSink {
 public:
  LogCapture() { google::AddLogSink(this); }
  ~LogCapture() override { google::RemoveLogSink(this); }
  void send(google::LogSeverity, const char*, const char*, int, const std::tm*, const char* message,
            size_t size) override {
    std::lock_guard<std::mutex> lock(mutex_);
    text_.append(message, size).push_back('\n');
  }
  bool WaitFor(const std::string& needle) {
    return Eventually([&] { return Contains(needle); });
  }
  bool Contains(const std::string& needle) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return text_.find(needle) != std::string::npos;
  }
  std::string text() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return text_;
  }

 private:
  mutable std::mutex mutex_;
  std::string text_;
};

class TlsSecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = (std::filesystem::temp_directory_path() /
            ("dslam_tls_" + std::to_string(getpid()) + "_" + info->name()))
               .string();
    certs_ = std::make_unique<TestCertificates>(dir_);
    ca_ = certs_->MakeCa("ca");
    server_files_ = certs_->MakeLeaf("ca", "mnode");
    client_files_ = certs_->MakeLeaf("ca", "enode-1");
  }
  void TearDown() override {
    server_.Stop();
    std::filesystem::remove_all(dir_);
  }

  static std::shared_ptr<TlsContext> Load(const TlsOptions& options, TlsUse use) {
    auto tls = TlsContext::Load(options, use);
    EXPECT_TRUE(tls.ok()) << tls.message();
    return tls.ok() ? *tls : nullptr;
  }
  // The server presents its certificate; with `require_client_cert`, clients must present
  // one signed by the CA.
  std::shared_ptr<TlsContext> ServerTls(bool require_client_cert = false) const {
    return Load({server_files_.cert, server_files_.key, require_client_cert ? ca_ : ""},
                TlsUse::kAccept);
  }
  // The client checks the server against `ca`; presents `own` when given.
  static std::shared_ptr<TlsContext> ClientTls(const std::string& ca, const LeafFiles& own = {},
                                               bool verify_host = false) {
    return Load({own.cert, own.key, ca, verify_host}, TlsUse::kConnect);
  }

  void StartServer(std::shared_ptr<TlsContext> tls, const std::string& key = "") {
    ServerOptions options;
    options.node_id = 100;
    options.connection.auth_key = key;
    options.connection.tls = std::move(tls);
    options.connection.handshake_timeout = std::chrono::milliseconds(2000);
    ServerCallbacks callbacks;
    callbacks.on_connected = [this](const PeerInfo& p) { connected_.Add(p); };
    callbacks.on_message = [this](const PeerInfo& p, Envelope) { messages_.Add(p.node_id); };
    callbacks.on_disconnected = [this](const PeerInfo&, const Status& s) {
      disconnected_.Add(s.message());
    };
    ASSERT_TRUE(server_.Start(options, callbacks).ok());
  }
  ClientOptions ClientFor(uint32_t node, std::shared_ptr<TlsContext> tls,
                          const std::string& key = "") const {
    ClientOptions client;
    client.port = server_.port();
    client.node_id = node;
    client.initial_backoff = std::chrono::milliseconds(20);
    client.max_backoff = std::chrono::milliseconds(200);
    client.connection.auth_key = key;
    client.connection.tls = std::move(tls);
    return client;
  }

  // A client sends a pose graph (its Hello carries kHelloMarker), the server answers with a
  // merge command carrying kCommandMarker; both arrive. Returns what a proxy in the middle
  // saw in each direction.
  void ExchangeThroughProxy(std::shared_ptr<TlsContext> server_tls,
                            std::shared_ptr<TlsContext> client_tls, std::string* up,
                            std::string* down) {
    StartServer(std::move(server_tls));
    testing::FaultProxy proxy(server_.port());
    proxy.Record(size_t{1} << 20);
    ClientOptions options = ClientFor(1, std::move(client_tls));
    options.port = proxy.port();
    options.listen_address = kHelloMarker;
    Inbox<int> up_inbox;
    Inbox<Envelope> received;
    ClientCallbacks callbacks;
    callbacks.on_connected = [&](const HelloAck&) { up_inbox.Add(1); };
    callbacks.on_message = [&](Envelope e) { received.Add(std::move(e)); };
    Client client;
    ASSERT_TRUE(client.Start(options, callbacks).ok());
    ASSERT_TRUE(up_inbox.WaitForCount(1));
    ASSERT_TRUE(connected_.WaitForCount(1));
    EXPECT_EQ(connected_.Items()[0].listen_address, kHelloMarker);
    ASSERT_TRUE(client.Send(testing::MakeTestPoseGraph(1, 3), Priority::kBulk).ok());
    ASSERT_TRUE(messages_.WaitForCount(1));
    MergeCommand merge = testing::MakeTestMerge(2);
    merge.peer_address = kCommandMarker;
    ASSERT_TRUE(server_.Send(1, merge, Priority::kControl).ok());
    ASSERT_TRUE(received.WaitForCount(1));
    const std::vector<Envelope> items = received.Items();
    const auto* got = std::get_if<MergeCommand>(&items[0].payload);
    ASSERT_NE(got, nullptr);
    EXPECT_EQ(got->peer_address, kCommandMarker);
    client.Stop();
    *up = proxy.Recorded(true);
    *down = proxy.Recorded(false);
  }

  std::string dir_;
  std::unique_ptr<TestCertificates> certs_;
  std::string ca_;
  LeafFiles server_files_, client_files_;
  Inbox<PeerInfo> connected_;
  Inbox<uint32_t> messages_;
  Inbox<std::string> disconnected_;
  Server server_;
};

TEST_F(TlsSecurityTest, TlsClientAndServerExchangeEnvelopesBothWaysUnreadableOnTheWire) {
  std::string up, down;
  ExchangeThroughProxy(ServerTls(), ClientTls(ca_), &up, &down);
  ASSERT_GE(up.size(), 3u);
  EXPECT_EQ(up[0], '\x16') << "the client's first bytes are a TLS handshake record";
  EXPECT_EQ(up[1], '\x03');
  EXPECT_EQ(up.find(kHelloMarker), std::string::npos);
  EXPECT_EQ(down.find(kCommandMarker), std::string::npos);
  EXPECT_EQ(up.find("dslam"), std::string::npos);  // Hello.software
}

// The same exchange without TLS: the proxy does see the markers (so the test above is
// meaningful).
TEST_F(TlsSecurityTest, PlainLinkIsReadableOnTheWire) {
  std::string up, down;
  ExchangeThroughProxy(nullptr, nullptr, &up, &down);
  EXPECT_NE(up.find(kHelloMarker), std::string::npos);
  EXPECT_NE(down.find(kCommandMarker), std::string::npos);
}

TEST_F(TlsSecurityTest, SharedKeyHandshakeWorksInsideTls) {
  LogCapture log;
  StartServer(ServerTls(), kKey);
  {
    Client client;
    Inbox<int> up;
    ASSERT_TRUE(client
                    .Start(ClientFor(1, ClientTls(ca_), kKey),
                           {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}})
                    .ok());
    ASSERT_TRUE(up.WaitForCount(1));
    ASSERT_TRUE(client.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
    EXPECT_TRUE(messages_.WaitForCount(1));
    EXPECT_TRUE(log.WaitFor("authenticated, TLSv1.3")) << log.text();
  }
  {  // Wrong key over a valid TLS link: refused by the HMAC check, permanently.
    Client client;
    Inbox<HelloRefuse> refused;
    ClientCallbacks callbacks;
    callbacks.on_refused = [&](const HelloRefuse& r) { refused.Add(r); };
    ASSERT_TRUE(
        client.Start(ClientFor(2, ClientTls(ca_), "another-key-of-enough-length"), callbacks).ok());
    ASSERT_TRUE(refused.WaitForCount(1));
    EXPECT_EQ(refused.Items()[0].reason, RefuseReason::kAuthFailed);
    EXPECT_TRUE(Eventually([&] { return client.failed(); }));
  }
  {  // No key over TLS: refused too (TLS does not replace the shared key).
    Client client;
    ASSERT_TRUE(client.Start(ClientFor(3, ClientTls(ca_)), {}).ok());
    EXPECT_TRUE(Eventually([&] { return client.failed(); }));
  }
  EXPECT_EQ(connected_.Items().size(), 1u);
  EXPECT_EQ(messages_.Items().size(), 1u);
}

TEST_F(TlsSecurityTest, PlainClientIsRefusedAndServerKeepsServingTls) {
  LogCapture log;
  StartServer(ServerTls());
  Client plain;
  ASSERT_TRUE(plain.Start(ClientFor(2, nullptr), {}).ok());
  ASSERT_TRUE(plain.Send(testing::MakeTestPoseGraph(2, 2), Priority::kBulk).ok());
  EXPECT_TRUE(log.WaitFor("TLS handshake failed")) << log.text();
  EXPECT_TRUE(log.Contains("the peer does not speak TLS")) << log.text();
  {  // A raw plain Hello: the connection is closed.
    RawPeer raw(server_.port());
    ASSERT_TRUE(raw.connected());
    Hello hello{5, NodeRole::kEnode, kProtocolVersion, "", "test", ""};
    raw.SendEnvelope({kProtocolVersion, 1, 5, hello});
    EXPECT_TRUE(raw.WaitClosed());
  }
  EXPECT_FALSE(plain.connected());
  plain.Stop();
  // The server still serves TLS clients.
  Client good;
  Inbox<int> up;
  ASSERT_TRUE(
      good.Start(ClientFor(3, ClientTls(ca_)), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}})
          .ok());
  ASSERT_TRUE(up.WaitForCount(1));
  ASSERT_TRUE(good.Send(testing::MakeTestPoseGraph(3, 2), Priority::kBulk).ok());
  EXPECT_TRUE(messages_.WaitForCount(1));
  ASSERT_EQ(connected_.Items().size(), 1u);
  EXPECT_EQ(connected_.Items()[0].node_id, 3u);
}

// A peer that connects and never starts the TLS handshake is closed by the handshake
// timeout (2 s here), like one that never sends its Hello.
TEST_F(TlsSecurityTest, SilentPeerIsClosedByTheHandshakeTimeout) {
  LogCapture log;
  StartServer(ServerTls());
  RawPeer silent(server_.port(), std::chrono::milliseconds(6000));
  ASSERT_TRUE(silent.connected());
  EXPECT_TRUE(silent.WaitClosed());
  EXPECT_TRUE(log.WaitFor("handshake timeout after 2000 ms")) << log.text();
}

TEST_F(TlsSecurityTest, TlsClientAgainstPlainServerIsRefused) {
  LogCapture log;
  StartServer(nullptr);
  Client tls;
  ASSERT_TRUE(tls.Start(ClientFor(2, ClientTls(ca_)), {}).ok());
  EXPECT_TRUE(log.WaitFor("the peer speaks TLS and this link is plain")) << log.text();
  EXPECT_TRUE(log.WaitFor("TLS handshake failed")) << log.text();
  EXPECT_FALSE(tls.connected());
  tls.Stop();
  Client plain;
  Inbox<int> up;
  ASSERT_TRUE(
      plain.Start(ClientFor(3, nullptr), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  EXPECT_TRUE(up.WaitForCount(1));
  ASSERT_EQ(connected_.Items().size(), 1u);
  EXPECT_EQ(connected_.Items()[0].node_id, 3u);
}

// A server whose certificate another CA signed (e.g. an impostor mnode) is refused by the
// client, and the server sees the client's alert.
TEST_F(TlsSecurityTest, ClientWithAnotherCaIsRefused) {
  LogCapture log;
  const std::string rogue_ca = certs_->MakeCa("rogue-ca");
  StartServer(ServerTls());
  Client client;
  Inbox<int> up;
  ASSERT_TRUE(client
                  .Start(ClientFor(2, ClientTls(rogue_ca)),
                         {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}})
                  .ok());
  ASSERT_TRUE(client.Send(testing::MakeTestPoseGraph(2, 2), Priority::kBulk).ok());
  EXPECT_TRUE(log.WaitFor("certificate verify failed: the peer's certificate is not trusted"))
      << log.text();
  EXPECT_TRUE(log.WaitFor("unknown ca")) << log.text();  // the server's side
  EXPECT_FALSE(client.connected());
  EXPECT_TRUE(up.Items().empty());
  EXPECT_TRUE(connected_.Items().empty());
  EXPECT_TRUE(messages_.Items().empty());
}

TEST_F(TlsSecurityTest, MutualTlsRefusesClientsWithoutATrustedCertificate) {
  LogCapture log;
  certs_->MakeCa("rogue-ca");
  const LeafFiles rogue = certs_->MakeLeaf("rogue-ca", "enode-rogue");
  StartServer(ServerTls(/*require_client_cert=*/true));
  Client no_cert;
  ASSERT_TRUE(no_cert.Start(ClientFor(2, ClientTls(ca_)), {}).ok());
  EXPECT_TRUE(log.WaitFor("peer did not return a certificate")) << log.text();
  no_cert.Stop();
  Client untrusted;
  ASSERT_TRUE(untrusted.Start(ClientFor(3, ClientTls(ca_, rogue)), {}).ok());
  EXPECT_TRUE(log.WaitFor("certificate verify failed: the peer's certificate is not trusted"))
      << log.text();
  untrusted.Stop();
  EXPECT_TRUE(connected_.Items().empty());
  // A trusted certificate claims only the node id it names (CN=enode-1 here).
  Client impostor;
  ASSERT_TRUE(impostor.Start(ClientFor(4, ClientTls(ca_, client_files_)), {}).ok());
  EXPECT_TRUE(log.WaitFor("issued to 'enode-1', not to node 4")) << log.text();
  impostor.Stop();
  EXPECT_TRUE(connected_.Items().empty());
  Client good;
  Inbox<int> up;
  ASSERT_TRUE(good.Start(ClientFor(1, ClientTls(ca_, client_files_)),
                         {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}})
                  .ok());
  ASSERT_TRUE(up.WaitForCount(1));
  ASSERT_TRUE(good.Send(testing::MakeTestPoseGraph(1, 2), Priority::kBulk).ok());
  EXPECT_TRUE(messages_.WaitForCount(1));
  ASSERT_EQ(connected_.Items().size(), 1u);
  EXPECT_EQ(connected_.Items()[0].node_id, 1u);
}

TEST_F(TlsSecurityTest, VerifyHostChecksTheServerCertificateNamesTheHost) {
  LogCapture log;
  LeafSpec dns_only;
  dns_only.subject_alt_names = {"DNS:mnode.example"};
  const LeafFiles other_host = certs_->MakeLeaf("ca", "mnode-elsewhere", dns_only);
  StartServer(Load({other_host.cert, other_host.key, ""}, TlsUse::kAccept));
  {
    Client client;  // connects to 127.0.0.1, the certificate names mnode.example only
    ASSERT_TRUE(client.Start(ClientFor(2, ClientTls(ca_, {}, /*verify_host=*/true)), {}).ok());
    EXPECT_TRUE(log.WaitFor("does not name the host connected to")) << log.text();
    EXPECT_FALSE(client.connected());
  }
  {
    Client client;  // without the host check the CA's signature is enough
    Inbox<int> up;
    ASSERT_TRUE(
        client
            .Start(ClientFor(3, ClientTls(ca_)), {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}})
            .ok());
    EXPECT_TRUE(up.WaitForCount(1));
  }
  server_.Stop();
  Server named;  // a certificate with IP:127.0.0.1 passes the host check
  ServerOptions options;
  options.node_id = 101;
  options.connection.tls = ServerTls();
  ASSERT_TRUE(named.Start(options, {}).ok());
  Client client;
  Inbox<int> up;
  ClientOptions client_options = ClientFor(4, ClientTls(ca_, {}, /*verify_host=*/true));
  client_options.port = named.port();
  ASSERT_TRUE(client.Start(client_options, {[&](const HelloAck&) { up.Add(1); }, {}, {}, {}}).ok());
  EXPECT_TRUE(up.WaitForCount(1));
}

TEST_F(TlsSecurityTest, BadCertificateAndKeyFilesGiveClearErrors) {
  const auto error = [](const TlsOptions& options, TlsUse use) {
    auto tls = TlsContext::Load(options, use);
    return tls.ok() ? std::string("loaded") : tls.message();
  };
  const auto has = [](const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  };
  const std::string missing = dir_ + "/missing.pem";
  const std::string garbage = certs_->WriteFile("garbage.pem", "this is not a certificate\n");
  const LeafFiles other = certs_->MakeLeaf("ca", "other");
  LeafSpec expired_spec;
  expired_spec.valid_from_s = -2 * 24 * 3600;
  expired_spec.valid_to_s = -24 * 3600;
  const LeafFiles expired = certs_->MakeLeaf("ca", "expired", expired_spec);
  LeafSpec encrypted_spec;
  encrypted_spec.key_passphrase = "secret passphrase";
  const LeafFiles encrypted = certs_->MakeLeaf("ca", "encrypted", encrypted_spec);
  const std::string& cert = server_files_.cert;
  const std::string& key = server_files_.key;

  std::string e = error({missing, key, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "cannot read --tls-cert") && has(e, missing)) << e;
  e = error({cert, missing, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "cannot read --tls-key") && has(e, missing)) << e;
  e = error({"", "", missing}, TlsUse::kConnect);
  EXPECT_TRUE(has(e, "cannot read --tls-ca") && has(e, missing)) << e;
  e = error({garbage, key, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "is not a PEM certificate") && has(e, garbage)) << e;
  e = error({cert, garbage, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "is not a usable PEM private key") && has(e, garbage)) << e;
  e = error({cert, other.key, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "does not belong to --tls-cert")) << e;
  e = error({cert, encrypted.key, ""}, TlsUse::kAccept);  // never prompts for a pass phrase
  EXPECT_TRUE(has(e, "is not a usable PEM private key (it must be unencrypted)")) << e;
  e = error({expired.cert, expired.key, ""}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "has expired") && has(e, expired.cert)) << e;
  e = error({"", "", garbage}, TlsUse::kConnect);
  EXPECT_TRUE(has(e, "holds no PEM CA certificate") && has(e, garbage)) << e;
  e = error({cert, "", ca_}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "--tls-cert needs --tls-key")) << e;
  e = error({"", key, ca_}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "--tls-key needs --tls-cert")) << e;
  e = error({"", "", ca_}, TlsUse::kAccept);
  EXPECT_TRUE(has(e, "TLS needs --tls-cert and --tls-key")) << e;
  e = error({cert, key, ""}, TlsUse::kAcceptAndConnect);
  EXPECT_TRUE(has(e, "TLS needs --tls-ca")) << e;
  EXPECT_EQ(error({cert, key, ca_}, TlsUse::kAcceptAndConnect), "loaded");
  EXPECT_EQ(error({"", "", ca_}, TlsUse::kConnect), "loaded");
}

}  // namespace
}  // namespace dslam::common
