#include "net_test_util.h"

#include <sys/socket.h>
#include <sys/time.h>

#include <boost/asio/write.hpp>

namespace dslam::common::testing {

RawPeer::RawPeer(uint16_t port, std::chrono::milliseconds read_timeout) : socket_(io_) {
  boost::system::error_code ec;
  socket_.connect({boost::asio::ip::make_address("127.0.0.1"), port}, ec);
  connected_ = !ec;
  if (!connected_) return;
  timeval tv{};
  tv.tv_sec = read_timeout.count() / 1000;
  tv.tv_usec = (read_timeout.count() % 1000) * 1000;
  setsockopt(socket_.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
}

bool RawPeer::SendBytes(const std::string& bytes) {
  boost::system::error_code ec;
  boost::asio::write(socket_, boost::asio::buffer(bytes), ec);
  return !ec;
}

bool RawPeer::SendEnvelope(const Envelope& envelope) {
  auto bytes = Encode(envelope);
  return bytes.ok() && SendBytes(EncodeFrame(*bytes));
}

Result<Envelope> RawPeer::ReadEnvelope() {
  while (true) {
    while (next_frame_ < frames_.size()) {
      auto envelope = Decode(frames_[next_frame_++]);
      if (!envelope.ok()) return envelope.status();
      if (auto* fragment = std::get_if<Fragment>(&envelope->payload)) {
        auto whole = assembler_.Add(*fragment);
        if (!whole.ok()) return whole.status();
        if (!whole->has_value()) continue;
        return Decode(**whole);
      }
      return envelope;
    }
    frames_.clear();
    next_frame_ = 0;
    char buffer[65536];
    boost::system::error_code ec;
    const size_t n = socket_.read_some(boost::asio::buffer(buffer), ec);
    if (ec) return Status::Error("read: " + ec.message());
    DSLAM_RETURN_IF_ERROR(decoder_.Feed(buffer, n, &frames_));
  }
}

bool RawPeer::Handshake(uint32_t node_id) {
  Hello hello;
  hello.node_id = node_id;
  hello.role = NodeRole::kEnode;
  if (!SendEnvelope({kProtocolVersion, ++sequence_, node_id, hello})) return false;
  auto reply = ReadEnvelope();
  return reply.ok() && std::holds_alternative<HelloAck>(reply->payload);
}

bool RawPeer::WaitClosed() {
  char buffer[65536];
  while (true) {
    boost::system::error_code ec;
    socket_.read_some(boost::asio::buffer(buffer), ec);
    if (ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset) return true;
    if (ec) return false;  // timeout
  }
}

}  // namespace dslam::common::testing
