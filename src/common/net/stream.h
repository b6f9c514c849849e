// The byte stream under a Connection: a plain TCP socket, or TLS over one
// (boost::asio::ssl::stream, contexts from common/net/tls.h). The Connection calls it from its
// strand only, with at most one read and one write outstanding, and only after Handshake
// has completed. The framing above is the same either way (docs/protocol.md).
#pragma once

#include <array>
#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <functional>
#include <memory>
#include <string>

#include "common/core/status.h"
#include "common/net/tls.h"

namespace dslam::common {

enum class StreamSide { kAccepted, kConnected };

class Stream {
 public:
  using IoHandler = std::function<void(const boost::system::error_code&, size_t)>;
  virtual ~Stream() = default;

  // The TCP layer: endpoints, socket options, executor; closing it ends the stream.
  virtual boost::asio::ip::tcp::socket& socket() = 0;
  virtual bool tls() const = 0;
  // TLS: the TLS handshake, checking the peer's certificate (`done` gets an error that says
  // why it failed, e.g. "certificate verify failed (unable to get local issuer
  // certificate)"); plain: `done` at once, with Ok.
  virtual void Handshake(std::function<void(const Status&)> done) = 0;
  virtual void ReadSome(boost::asio::mutable_buffer buffer, IoHandler handler) = 0;
  // Writes all of both buffers.
  virtual void Write(std::array<boost::asio::const_buffer, 2> buffers, IoHandler handler) = 0;
  // "plain", or the protocol and cipher after the handshake (e.g. "TLSv1.3
  // TLS_AES_256_GCM_SHA384").
  virtual std::string Describe() const = 0;
  // TLS, after the handshake: the subject common name of the certificate the peer presented
  // (verified against the CA); empty when plain or when the peer presented none.
  virtual std::string PeerCommonName() const { return ""; }
  // True for a read error that is the peer ending the stream (EOF, or for TLS the socket
  // closed without a close_notify: the length-prefixed framing detects cut frames).
  virtual bool IsEndOfStream(const boost::system::error_code& ec) const;
  // A read or write error in words, with a hint for TLS failures (e.g. the peer's alert
  // "tlsv1 alert unknown ca" after TLS 1.3 has finished the handshake on this side).
  virtual std::string Explain(const boost::system::error_code& ec) const { return ec.message(); }
};

// `tls` null: plain TCP. Otherwise TLS as the accepting or connecting side (`tls` must have
// been loaded for that use); with TlsContext::verify_host a connecting side also checks
// that the server certificate names `host`.
std::unique_ptr<Stream> MakeStream(boost::asio::ip::tcp::socket socket,
                                   const std::shared_ptr<TlsContext>& tls, StreamSide side,
                                   const std::string& host = "");

// Do these first bytes of a connection look like a TLS record (handshake or alert)? Lets a
// plain side say "the peer speaks TLS" instead of "bad frame".
bool LooksLikeTls(const char* data, size_t size);

}  // namespace dslam::common
