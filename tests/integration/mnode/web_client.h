// Test helper: Boost.Beast's own synchronous HTTP and WebSocket clients, against 127.0.0.1.
#pragma once

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <string>

namespace dslam::testing {

struct HttpReply {
  int status = 0;  // 0: no answer
  std::string body;
  std::string location, set_cookie, content_type;
};

inline HttpReply HttpGet(uint16_t port, const std::string& target, const std::string& cookie = "",
                         const std::string& host = "") {
  namespace beast = boost::beast;
  namespace http = beast::http;
  boost::asio::io_context io;
  beast::tcp_stream stream(io);
  beast::error_code ec;
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port),
                 ec);
  if (ec) return {};
  http::request<http::empty_body> req(http::verb::get, target, 11);
  req.set(http::field::host, host.empty() ? "127.0.0.1:" + std::to_string(port) : host);
  if (!cookie.empty()) req.set(http::field::cookie, cookie);
  http::write(stream, req, ec);
  if (ec) return {};
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res, ec);
  if (ec) return {};
  HttpReply r;
  r.status = static_cast<int>(res.result_int());
  r.body = res.body();
  r.location = std::string(res[http::field::location]);
  r.set_cookie = std::string(res[http::field::set_cookie]);
  r.content_type = std::string(res[http::field::content_type]);
  return r;
}

// A WebSocket to `target` (the mnode's /ws by default); handshake errors come back in `error`.
class WsClient {
 public:
  explicit WsClient(uint16_t port, const std::string& cookie = "", const std::string& origin = "",
                    const std::string& target = "/ws")
      : ws_(io_) {
    namespace beast = boost::beast;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).connect(
        boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port), ec);
    if (ec) {
      error = ec.message();
      return;
    }
    ws_.set_option(
        beast::websocket::stream_base::decorator([&](beast::websocket::request_type& req) {
          if (!cookie.empty()) req.set(beast::http::field::cookie, cookie);
          if (!origin.empty()) req.set(beast::http::field::origin, origin);
        }));
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(beast::websocket::stream_base::timeout::suggested(beast::role_type::client));
    ws_.handshake("127.0.0.1:" + std::to_string(port), target, ec);
    if (ec) error = ec.message();
  }
  bool Write(const std::string& text) {
    boost::beast::error_code ec;
    ws_.text(true);
    ws_.write(boost::asio::buffer(text), ec);
    return !ec;
  }
  // The next text message ("" on error or close).
  std::string Read() {
    boost::beast::flat_buffer buffer;
    boost::beast::error_code ec;
    ws_.read(buffer, ec);
    if (ec) return "";
    return boost::beast::buffers_to_string(buffer.data());
  }
  void Close() {
    boost::beast::error_code ec;
    ws_.close(boost::beast::websocket::close_code::normal, ec);
  }
  std::string error;

 private:
  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
};

}  // namespace dslam::testing
