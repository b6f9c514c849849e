// The mnode's web view in a real browser: headless Chromium, driven over its DevTools
// protocol (a WebSocket, with Beast's client), loads the page while two enodes send rendered
// keyframes of the same place, each in its own map frame; the test waits until the page
// shows the merge, checks the graph's elements in the DOM and saves a screenshot
// (test_out/web/mnode_view.png). Skipped when chromium is not installed.
#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "common/net/mnode_link.h"
#include "mnode/app.h"
#include "render/paths.h"
#include "support/output_files.h"
#include "support/rendered_keyframe.h"
#include "web_client.h"

extern char** environ;

namespace dslam::mnode {
namespace {

std::string FindChromium() {
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "/usr/bin";
    for (size_t start = 0; start <= dirs.size();) {
      size_t end = dirs.find(':', start);
      if (end == std::string::npos) end = dirs.size();
      const std::string candidate = dirs.substr(start, end - start) + "/" + name;
      if (access(candidate.c_str(), X_OK) == 0) return candidate;
      start = end + 1;
    }
  }
  return "";
}

pid_t Spawn(std::vector<std::string> args, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

// A DevTools session on one page: commands by id, answers matched by id.
class DevTools {
 public:
  DevTools(uint16_t port, const std::string& target) : ws_(port, "", "", target) {}
  bool ok() const { return ws_.error.empty(); }
  std::string Call(const std::string& method, const std::string& params) {
    const int id = ++id_;
    if (!ws_.Write("{\"id\": " + std::to_string(id) + ", \"method\": \"" + method +
                   "\", \"params\": " + params + "}"))
      return "";
    const std::string tag = "\"id\":" + std::to_string(id) + ",";
    for (int i = 0; i < 1000; ++i) {  // events may come in between
      std::string reply = ws_.Read();
      if (reply.empty()) return "";
      if (reply.find(tag) != std::string::npos) return reply;
    }
    return "";
  }
  // Evaluates an expression whose value is a string without quotes in it.
  std::string Evaluate(const std::string& expression) {
    const std::string reply = Call("Runtime.evaluate", "{\"expression\": \"" + expression + "\"}");
    const size_t at = reply.find("\"value\":\"");
    if (at == std::string::npos) return "";
    return reply.substr(at + 9, reply.find('"', at + 9) - at - 9);
  }

 private:
  dslam::testing::WsClient ws_;
  int id_ = 0;
};

// Ends the browser however the test ends.
struct Browser {
  pid_t pid = -1;
  ~Browser() {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
  }
};

std::string Base64Decode(const std::string& text) {
  std::string out(3 * text.size() / 4 + 3, '\0');
  const int n = EVP_DecodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(text.data()),
                                static_cast<int>(text.size()));
  if (n < 0) return "";
  size_t padding = 0;
  for (size_t i = text.size(); i > 0 && text[i - 1] == '='; --i) ++padding;
  out.resize(static_cast<size_t>(n) - padding);
  return out;
}

TEST(MnodeBrowser, ChromiumShowsTheMergeOfTwoRenderedMaps) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium not installed (apt-get install chromium)";
  const std::string out = std::string(DSLAM_BINARY_DIR) + "/test_out/web";
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out + "/profile");

  AppOptions options;
  options.listen = "127.0.0.1:0";
  options.http = "127.0.0.1:0";
  options.out_dir = out + "/mnode";
  options.threads = 1;
  options.merge_threshold = 60;
  App app(options);
  ASSERT_TRUE(app.Start().ok());
  const std::string address = app.http_address();

  Browser browser;
  browser.pid =
      Spawn({chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
             "--no-first-run", "--remote-debugging-port=0", "--user-data-dir=" + out + "/profile",
             "--window-size=1400,1000", "http://" + address + "/"},
            out + "/chromium.log");
  ASSERT_GT(browser.pid, 0);
  // Chromium writes its DevTools port into the profile once it listens.
  int devtools_port = 0;
  for (int i = 0; i < 300 && devtools_port == 0; ++i) {
    std::ifstream(out + "/profile/DevToolsActivePort") >> devtools_port;
    if (devtools_port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_GT(devtools_port, 0) << dslam::testing::ReadText(out + "/chromium.log");
  std::string page_socket;
  const std::regex page_url(
      "\"webSocketDebuggerUrl\": \"ws://127\\.0\\.0\\.1:[0-9]+(/devtools/page/[^\"]+)\"");
  for (int i = 0; i < 100 && page_socket.empty(); ++i) {
    const std::string list =
        dslam::testing::HttpGet(static_cast<uint16_t>(devtools_port), "/json/list").body;
    std::smatch m;
    if (std::regex_search(list, m, page_url))
      page_socket = m[1];
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_FALSE(page_socket.empty());

  // Two enodes over the same stretch of path A, 0.1 s apart; node 2's map is its own frame
  // (rotated, shifted, scaled), which the merge has to undo for the joint panel.
  const common::PinholeCamera camera = tools::DefaultCamera(640, 480);
  auto scene = tools::BuildScene({});
  ASSERT_TRUE(scene.ok()) << scene.message();
  auto path = tools::FindSequence("S01-A-0");
  ASSERT_TRUE(path.ok());
  tools::Rasteriser rasteriser(&*scene, camera);
  const common::Sim3d map2_from_world(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d(0.3, -0.1, 0.5), 0.7);
  common::MnodeLink link1, link2;
  ASSERT_TRUE(link1.Start("127.0.0.1", app.port(), 1, "127.0.0.1:6001", {}).ok());
  ASSERT_TRUE(link2.Start("127.0.0.1", app.port(), 2, "127.0.0.1:6002", {}).ok());
  for (uint32_t i = 0; i < 8; ++i) {
    const double t = 1.0 + 0.3 * i;
    common::Keyframe a =
        testing::RenderedKeyframe(rasteriser, camera, tools::WorldFromCam(*path, t), {1, i});
    a.timestamp_s = t;
    common::Keyframe b =
        testing::RenderedKeyframe(rasteriser, camera, tools::WorldFromCam(*path, t + 0.1), {2, i});
    b.timestamp_s = t + 0.1;
    b.map_from_kf = map2_from_world * b.map_from_kf;
    ASSERT_TRUE(link1.SendKeyframe(std::move(a)));
    ASSERT_TRUE(link2.SendKeyframe(std::move(b)));
  }

  DevTools page(static_cast<uint16_t>(devtools_port), page_socket);
  ASSERT_TRUE(page.ok());
  // What the DOM holds, as one line the test can compare.
  const std::string probe =
      "[`merges=${document.body.dataset.merges}`,"
      "`vertices=${document.querySelectorAll('#graph circle.vertex').length}`,"
      "`merged_edges=${document.querySelectorAll('#graph line.edge.merged').length}`,"
      "`rows=${document.querySelectorAll('tr.node-row').length}`,"
      "`merged_panels=${document.querySelectorAll('svg.map-panel.merged').length}`,"
      "`merged_keyframes=${document.querySelectorAll('svg.map-panel.merged circle.kf').length}`,"
      "`merge_events=${document.querySelectorAll('#events li.ev-merge').length}`].join(' ')";
  // Both nodes, their merged edge, one joint panel with all 16 keyframes, the merge listed.
  const std::string merged =
      "merges=1 vertices=2 merged_edges=1 rows=2 merged_panels=1 merged_keyframes=16 "
      "merge_events=1";
  std::string dom;
  for (int i = 0; i < 150 && dom != merged; ++i) {  // up to ~30 s on a busy machine
    if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    dom = page.Evaluate(probe);
  }
  EXPECT_EQ(dom, merged) << "the page never showed the merge";
  EXPECT_EQ(page.Evaluate("document.getElementById('edge-1-2').getAttribute('class')"),
            "edge merged");

  const std::string shot = page.Call("Page.captureScreenshot", "{\"format\": \"png\"}");
  const size_t at = shot.find("\"data\":\"");
  ASSERT_NE(at, std::string::npos) << shot.substr(0, 200);
  const std::string png = Base64Decode(shot.substr(at + 8, shot.find('"', at + 8) - at - 8));
  ASSERT_GT(png.size(), 10000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  std::ofstream(out + "/mnode_view.png", std::ios::binary) << png;
  RecordProperty("screenshot", out + "/mnode_view.png");

  link1.Stop();
  link2.Stop();
  app.Stop();
}

}  // namespace
}  // namespace dslam::mnode
