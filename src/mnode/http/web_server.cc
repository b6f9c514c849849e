#include "mnode/http/web_server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "common/core/logging.h"
#include "common/net/auth.h"
#include "mnode/http/event_tail.h"
#include "mnode/http/web_page.h"

namespace dslam::mnode {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace websocket = boost::beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using Json = std::shared_ptr<const std::string>;
constexpr const char* kModule = "web";
constexpr const char* kCookie = "dslam_token";

std::string Hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

// The value of `name` in a query string ("a=1&token=x") or a Cookie header ("a=1; token=x").
std::string Field(std::string_view text, std::string_view name, char separator) {
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(separator, start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view item = text.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    if (item.size() > name.size() && item.substr(0, name.size()) == name &&
        item[name.size()] == '=')
      return std::string(item.substr(name.size() + 1));
    start = end + 1;
  }
  return "";
}

// The host part of "http://host:port" or "host:port".
std::string HostOf(std::string_view s) {
  if (const size_t scheme = s.find("://"); scheme != std::string_view::npos)
    s.remove_prefix(scheme + 3);
  return std::string(s.substr(0, s.find('/')));
}

}  // namespace

std::string WebToken(const std::string& key) {
  return Hex(common::HmacSha256(key, "dslam mnode web view v1")).substr(0, 32);
}

struct WebServer::Impl {
  class HttpSession;
  class WsSession;

  WebServerOptions options;
  Collect collect;
  // Io thread only (and Start/Stop while it is not running):
  std::unique_ptr<EventTail> events;
  std::vector<std::weak_ptr<WsSession>> sockets;
  int connections = 0;
  struct Seen {
    uint64_t bytes = 0, keyframes = 0;
    Clock::time_point bytes_at, keyframe_at;
    bool has_keyframe = false;
    double rate = 0;
  };
  std::map<uint32_t, Seen> seen;
  mutable std::mutex state_mutex;
  Json state;  // guarded by state_mutex
  // Declared after what the sessions touch: destroying io destroys the sessions it still holds.
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::steady_timer timer{io};
  std::thread thread;
  uint16_t port = 0;

  Json State() const {
    std::lock_guard<std::mutex> lock(state_mutex);
    return state;
  }

  // A new view, the activity derived from the last ones, the event log's new lines.
  Json TakeView() {
    MnodeView view = collect();
    const Clock::time_point now = Clock::now();
    for (const NodeStatus& n : view.status.nodes) {
      auto [it, first] = seen.try_emplace(n.node);
      Seen& s = it->second;
      if (first) {
        s.bytes = n.bytes_received;
        s.bytes_at = now;
      }
      const double dt = std::chrono::duration<double>(now - s.bytes_at).count();
      if (dt >= 0.9) {  // a rate over about a second, smoothed a little
        const double rate =
            static_cast<double>(n.bytes_received - std::min(n.bytes_received, s.bytes)) / dt;
        s.rate = first ? rate : 0.5 * s.rate + 0.5 * rate;
        s.bytes = n.bytes_received;
        s.bytes_at = now;
      }
      if (n.keyframes > s.keyframes) {
        s.keyframes = n.keyframes;
        s.keyframe_at = now;
        s.has_keyframe = true;
      }
      NodeActivity& a = view.activity[n.node];
      a.bytes_per_s = s.rate;
      a.last_keyframe_age_s =
          s.has_keyframe ? std::chrono::duration<double>(now - s.keyframe_at).count() : -1;
    }
    if (events) {
      events->Poll();
      view.events = events->Lines();
    }
    auto json = std::make_shared<const std::string>(ViewJson(view));
    std::lock_guard<std::mutex> lock(state_mutex);
    state = json;
    return json;
  }

  void Tick();
  void Accept();
  bool Authorised(const http::request<http::string_body>& req) const;
  bool HostAllowed(const std::string& host_header) const;
};

// One browser connection upgraded to WebSocket: gets the newest state, never a backlog.
class WebServer::Impl::WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(Impl* server, tcp::socket socket) : server_(server), ws_(std::move(socket)) {}
  ~WsSession() { --server_->connections; }

  void Run(const http::request<http::string_body>& req) {  // answered at once: not kept
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(4096);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->server_->sockets.push_back(self);
      self->Send(self->server_->State());
      self->Read();
    });
  }

  void Send(Json json) {
    pending_ = std::move(json);
    if (!writing_) Write();
  }

  void Close() { beast::get_lowest_layer(ws_).socket().close(); }

 private:
  void Write() {
    if (!pending_) return;
    writing_ = true;
    current_ = std::move(pending_);
    ws_.text(true);
    ws_.async_write(asio::buffer(*current_),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      self->writing_ = false;
                      if (!ec) self->Write();
                    });
  }
  // Browsers send nothing; reading keeps pings, pongs and the close handshake going.
  void Read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return;
      self->in_.clear();
      self->Read();
    });
  }

  Impl* server_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer in_;
  Json pending_, current_;
  bool writing_ = false;
};

// Plain HTTP/1.1 requests (keep-alive) until one asks for the WebSocket.
class WebServer::Impl::HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Impl* server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}
  ~HttpSession() {
    if (!upgraded_) --server_->connections;
  }

  void Read() {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(4096);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(
        stream_, buffer_, *parser_,
        [self = shared_from_this()](beast::error_code ec, size_t) { self->OnRead(ec); });
  }

 private:
  void OnRead(beast::error_code ec) {
    if (ec) return;  // closed, timed out or not HTTP: nothing to answer
    http::request<http::string_body> req = parser_->release();
    if (!server_->HostAllowed(std::string(req[http::field::host])))
      return Reply(Text(req, http::status::misdirected_request, "text/plain", "unknown host\n"));
    const std::string_view target(req.target().data(), req.target().size());
    const std::string path(target.substr(0, target.find('?')));
    if (websocket::is_upgrade(req) && path == "/ws") {
      // A page from another site may not open it: browsers always send Origin here.
      const auto origin = req.find(http::field::origin);
      const bool same_origin = origin == req.end() || HostOf(std::string(origin->value())) ==
                                                          std::string(req[http::field::host]);
      if (server_->Authorised(req) && same_origin) {
        upgraded_ = true;
        std::make_shared<WsSession>(server_, stream_.release_socket())->Run(req);
        return;
      }
      return Reply(Text(req, http::status::forbidden, "text/plain", "forbidden\n"));
    }
    Reply(Handle(req, target, path));
  }

  static http::response<http::string_body> Text(const http::request<http::string_body>& req,
                                                http::status status, const char* type,
                                                std::string body) {
    http::response<http::string_body> res(status, req.version());
    res.set(http::field::server, "dslam-mnode");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-store");
    res.set("X-Content-Type-Options", "nosniff");
    res.set("X-Frame-Options", "DENY");
    res.keep_alive(req.keep_alive());
    res.body() = std::move(body);
    if (req.method() == http::verb::head) {
      res.content_length(res.body().size());
      res.body().clear();
    } else {
      res.prepare_payload();
    }
    return res;
  }

  http::response<http::string_body> Handle(const http::request<http::string_body>& req,
                                           std::string_view target, const std::string& path) {
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return Text(req, http::status::method_not_allowed, "text/plain", "GET only\n");
    const bool authorised = server_->Authorised(req);
    if (path == "/" || path == "/index.html") {
      const size_t q = target.find('?');
      const std::string shown =
          q == std::string_view::npos ? "" : Field(target.substr(q + 1), "token", '&');
      if (!server_->options.token.empty() && !shown.empty()) {
        if (!common::MacEqual(shown, server_->options.token))
          return Text(req, http::status::unauthorized, "text/html; charset=utf-8", TokenPage(true));
        auto res = Text(req, http::status::see_other, "text/plain", "");
        res.set(http::field::location, "/");
        res.set(http::field::set_cookie,
                std::string(kCookie) + "=" + shown + "; Path=/; HttpOnly; SameSite=Strict");
        return res;
      }
      if (!authorised)
        return Text(req, http::status::unauthorized, "text/html; charset=utf-8", TokenPage(false));
      return Text(req, http::status::ok, "text/html; charset=utf-8", LivePage());
    }
    if (path == "/state.json") {
      if (!authorised) return Text(req, http::status::unauthorized, "text/plain", "token needed\n");
      return Text(req, http::status::ok, "application/json", *server_->State());
    }
    return Text(req, http::status::not_found, "text/plain", "not found\n");
  }

  void Reply(http::response<http::string_body> res) {
    auto message = std::make_shared<http::response<http::string_body>>(std::move(res));
    http::async_write(stream_, *message,
                      [self = shared_from_this(), message](beast::error_code ec, size_t) {
                        if (ec) return;
                        if (message->keep_alive()) return self->Read();
                        beast::error_code ignored;
                        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                      });
  }

  Impl* server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  bool upgraded_ = false;  // the WebSocket session counts the connection from then on
};

// Bound to loopback, only loopback names are answered: a page whose own name was made to point
// at 127.0.0.1 (DNS rebinding) would otherwise read the state as if it came from its own site.
bool WebServer::Impl::HostAllowed(const std::string& host_header) const {
  beast::error_code ec;
  const auto bound = asio::ip::make_address(options.host, ec);
  if (ec || !bound.is_loopback()) return true;
  std::string name = host_header;
  if (!name.empty() && name.front() == '[') {
    name = name.substr(1, name.find(']') - 1);
  } else if (const size_t colon = name.rfind(':'); colon != std::string::npos) {
    name.resize(colon);
  }
  if (name == "localhost") return true;
  const auto address = asio::ip::make_address(name, ec);
  return !ec && address.is_loopback();
}

bool WebServer::Impl::Authorised(const http::request<http::string_body>& req) const {
  if (options.token.empty()) return true;
  const auto cookie = req.find(http::field::cookie);
  if (cookie != req.end() &&
      common::MacEqual(
          Field(std::string_view(cookie->value().data(), cookie->value().size()), kCookie, ';'),
          options.token))
    return true;
  const std::string_view target(req.target().data(), req.target().size());
  const size_t q = target.find('?');
  return q != std::string_view::npos &&
         common::MacEqual(Field(target.substr(q + 1), "token", '&'), options.token);
}

void WebServer::Impl::Accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) {
      if (connections >= options.max_connections) {
        DSLAM_VLOG(1, kModule) << "connection refused: " << connections << " open already";
      } else {
        ++connections;
        std::make_shared<HttpSession>(this, std::move(socket))->Read();
      }
    }
    Accept();
  });
}

void WebServer::Impl::Tick() {
  timer.expires_after(
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.period_s)));
  timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    const Json json = TakeView();
    std::vector<std::weak_ptr<WsSession>> open;
    for (auto& weak : sockets) {
      if (auto socket = weak.lock()) {
        socket->Send(json);
        open.push_back(std::move(weak));
      }
    }
    sockets = std::move(open);
    Tick();
  });
}

WebServer::WebServer() = default;
WebServer::~WebServer() { Stop(); }

common::Status WebServer::Start(WebServerOptions options, Collect collect) {
  CHECK(!impl_) << "WebServer started twice";
  if (options.period_s <= 0) return common::Status::Error("web view period must be > 0");
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  impl->collect = std::move(collect);
  if (!impl->options.events_path.empty())
    impl->events =
        std::make_unique<EventTail>(impl->options.events_path, impl->options.events_kept);
  beast::error_code ec;
  const auto address = asio::ip::make_address(impl->options.host, ec);
  if (ec) return common::Status::Error("--http: '" + impl->options.host + "' is not an IP address");
  const tcp::endpoint endpoint(address, impl->options.port);
  impl->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(endpoint, ec);
  if (!ec) impl->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return common::Status::Error("--http: cannot listen on " + impl->options.host + ":" +
                                 std::to_string(impl->options.port) + ": " + ec.message());
  impl->port = impl->acceptor.local_endpoint().port();
  port_ = impl->port;
  impl->TakeView();
  impl->Accept();
  impl->Tick();
  impl->thread = std::thread([io = &impl->io] { io->run(); });
  impl_ = std::move(impl);
  return common::Status::Ok();
}

void WebServer::Stop() {
  if (!impl_) return;
  Impl* impl = impl_.get();
  asio::post(impl->io, [impl] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    impl->timer.cancel();
    for (auto& weak : impl->sockets)
      if (auto socket = weak.lock()) socket->Close();
    impl->io.stop();  // HTTP sessions still reading go away with their handlers
  });
  impl->thread.join();
  const Json json = impl->TakeView();  // the io thread is gone: no one else touches impl
  if (!impl->options.final_page.empty()) {
    std::ofstream out(impl->options.final_page, std::ios::trunc);
    out << FinalPage(*json);
    if (!out) DSLAM_LOG(WARNING, kModule) << "cannot write " << impl->options.final_page;
  }
  impl_.reset();
  port_ = 0;
}

std::string WebServer::LastState() const { return impl_ ? *impl_->State() : std::string(); }

}  // namespace dslam::mnode
