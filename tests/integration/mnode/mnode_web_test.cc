// The mnode's web view over real sockets, with Beast's own clients: the page, /state.json
// and the WebSocket on a live mnode with two enodes (MnodeLink); a merge puts both maps in one
// panel; the final page left at Stop; with --key-file nothing but the token page is served
// until the token is shown, and a WebSocket from another origin is refused.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "common/net/mnode_link.h"
#include "mnode/app.h"
#include "support/output_files.h"
#include "test_messages.h"
#include "web_client.h"

namespace dslam::mnode {
namespace {

using dslam::testing::HttpGet;
using dslam::testing::WsClient;

std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / (name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

uint16_t WebPort(const App& app) {
  const std::string address = app.http_address();
  return static_cast<uint16_t>(std::stoi(address.substr(address.rfind(':') + 1)));
}

// Polls /state.json until it contains `needle` (or ~10 s pass); returns the last one.
std::string WaitForState(uint16_t port, const std::string& needle, const std::string& cookie = "") {
  std::string body;
  for (int i = 0; i < 100; ++i) {
    body = HttpGet(port, "/state.json", cookie).body;
    if (body.find(needle) != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return body;
}

TEST(MnodeWeb, ServesPageStateAndLiveUpdatesOfTwoNodesAndTheirMerge) {
  const std::string out = TempDir("mnode_web_test");
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.http = "127.0.0.1:0";
  options.out_dir = out;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  ASSERT_EQ(app.http_address().rfind("127.0.0.1:", 0), 0u) << app.http_address();
  const uint16_t port = WebPort(app);

  const auto page = HttpGet(port, "/");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  EXPECT_NE(page.body.find("<svg id=\"graph\""), std::string::npos);
  EXPECT_NE(page.body.find("new WebSocket"), std::string::npos);
  EXPECT_EQ(page.body.find("<script src"), std::string::npos) << "everything is inline";
  EXPECT_EQ(page.body.find("https://"), std::string::npos) << "no CDN";
  EXPECT_EQ(HttpGet(port, "/other").status, 404);
  EXPECT_EQ(HttpGet(port, "/", "", "localhost:" + std::to_string(port)).status, 200);
  EXPECT_EQ(HttpGet(port, "/state.json", "", "rebound.example:" + std::to_string(port)).status, 421)
      << "bound to loopback, other names are not answered (DNS rebinding)";

  WsClient ws(port);
  ASSERT_TRUE(ws.error.empty()) << ws.error;
  EXPECT_NE(ws.Read().find("\"nodes\": []"), std::string::npos);  // the state at once

  common::MnodeLink link1, link2;
  ASSERT_TRUE(link1.Start("127.0.0.1", app.port(), 1, "127.0.0.1:6001", {}).ok());
  ASSERT_TRUE(link2.Start("127.0.0.1", app.port(), 2, "127.0.0.1:6002", {}).ok());
  for (uint32_t i = 0; i < 3; ++i) {
    common::Keyframe kf = common::testing::MakeTestKeyframe(1, i, 160, 120, 10);
    kf.map_from_kf.translation = Eigen::Vector3d(0.1 * i, 0, 0);
    ASSERT_TRUE(link1.SendKeyframe(std::move(kf)));
  }
  ASSERT_TRUE(link2.SendKeyframe(common::testing::MakeTestKeyframe(2, 0, 160, 120, 10)));
  std::string state = WaitForState(port, "\"keyframes\": 3");
  EXPECT_NE(state.find("{\"node\": 1, \"connected\": true, \"keyframes\": 3"), std::string::npos)
      << state;
  EXPECT_NE(state.find("{\"node\": 2, \"connected\": true, \"keyframes\": 1"), std::string::npos)
      << state;
  EXPECT_NE(state.find("\"event\": \"node_connected\""), std::string::npos) << "the event log";
  EXPECT_NE(state.find("{\"maps\": [\"1\"], \"merged\": false"), std::string::npos) << state;
  EXPECT_NE(state.find("{\"maps\": [\"2\"], \"merged\": false"), std::string::npos) << state;

  // The socket keeps getting states without being asked.
  std::string pushed;
  for (int i = 0; i < 40 && pushed.find("\"keyframes\": 3") == std::string::npos; ++i)
    pushed = ws.Read();
  EXPECT_NE(pushed.find("\"keyframes\": 3"), std::string::npos) << pushed;

  // A merge, as the overlap module would order it: both maps in node 1's frame, one panel.
  common::MergeCommand merge = common::testing::MakeTestMerge(2);
  ASSERT_TRUE(app.SendMerge(1, merge).ok());
  merge.peer_node = 1;
  merge.own_map_from_peer_map = merge.own_map_from_peer_map.Inverse();
  ASSERT_TRUE(app.SendMerge(2, merge).ok());
  state = WaitForState(port, "\"merged\": true");
  EXPECT_NE(state.find("{\"maps\": [\"1\", \"2\"], \"merged\": true"), std::string::npos) << state;
  EXPECT_NE(state.find("\"merges\": [{\"t\": "), std::string::npos) << state;
  EXPECT_NE(state.find(", \"a\": 1, \"b\": 2}]"), std::string::npos)
      << "one merge per pair: " << state;
  ws.Close();

  link1.Stop();
  link2.Stop();
  app.Stop();
  // The final page: the same page with the last state in it, readable without the mnode.
  const std::string final_page = dslam::testing::ReadText(out + "/view.html");
  EXPECT_NE(final_page.find("render({"), std::string::npos);
  EXPECT_NE(final_page.find("\"merged\": true"), std::string::npos);
  EXPECT_EQ(final_page.find("new WebSocket"), std::string::npos);
  std::filesystem::remove_all(out);
}

TEST(MnodeWeb, WithAKeyFileServesOnlyTheTokenPageUntilTheTokenIsShown) {
  const std::string out = TempDir("mnode_web_key_test");
  const std::string key_file = out + "/key";
  std::ofstream(key_file) << "0123456789abcdef0123456789abcdef\n";
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.http = "127.0.0.1:0";
  options.out_dir = out;
  options.key_file = key_file;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  const uint16_t port = WebPort(app);
  const std::string token = WebToken("0123456789abcdef0123456789abcdef");
  ASSERT_EQ(token.size(), 32u);

  const auto asked = HttpGet(port, "/");
  EXPECT_EQ(asked.status, 401);
  EXPECT_NE(asked.body.find("name=\"token\""), std::string::npos);
  EXPECT_EQ(asked.body.find("id=\"graph\""), std::string::npos);
  EXPECT_EQ(HttpGet(port, "/state.json").status, 401);
  EXPECT_EQ(HttpGet(port, "/?token=0123456789abcdef0123456789abcdef").status, 401)
      << "the key is not the token";
  EXPECT_FALSE(WsClient(port).error.empty()) << "no socket without the token";

  const auto shown = HttpGet(port, "/?token=" + token);
  EXPECT_EQ(shown.status, 303);
  EXPECT_EQ(shown.location, "/");
  EXPECT_EQ(shown.set_cookie.rfind("dslam_token=" + token + ";", 0), 0u) << shown.set_cookie;
  EXPECT_NE(shown.set_cookie.find("HttpOnly"), std::string::npos);
  const std::string cookie = "other=1; dslam_token=" + token;
  EXPECT_EQ(HttpGet(port, "/", cookie).status, 200);
  EXPECT_EQ(HttpGet(port, "/state.json", cookie).status, 200);
  WsClient ws(port, cookie, "http://127.0.0.1:" + std::to_string(port));
  EXPECT_TRUE(ws.error.empty()) << ws.error;
  EXPECT_NE(ws.Read().find("\"listen\""), std::string::npos);
  EXPECT_FALSE(WsClient(port, cookie, "http://evil.example").error.empty()) << "other origin";
  app.Stop();
  std::filesystem::remove_all(out);
}

TEST(MnodeWeb, RefusesAnAddressItCannotBindTo) {
  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.out_dir = TempDir("mnode_web_bad_test");
  options.http = "not-an-address:80";
  App app(options);
  EXPECT_FALSE(app.Start().ok());
  options.http = "nonsense";
  EXPECT_FALSE(options.Check().ok());
  std::filesystem::remove_all(options.out_dir);
}

}  // namespace
}  // namespace dslam::mnode
