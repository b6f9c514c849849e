#include "common/net/stream.h"

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509_vfy.h>

#include <boost/asio/ssl/error.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/write.hpp>

#include "common/core/logging.h"

namespace dslam::common {
namespace {

namespace asio = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = asio::ip::tcp;

class PlainStream final : public Stream {
 public:
  explicit PlainStream(tcp::socket socket) : socket_(std::move(socket)) {}
  tcp::socket& socket() override { return socket_; }
  bool tls() const override { return false; }
  void Handshake(std::function<void(const Status&)> done) override { done(Status::Ok()); }
  void ReadSome(asio::mutable_buffer buffer, IoHandler handler) override {
    socket_.async_read_some(buffer, std::move(handler));
  }
  void Write(std::array<asio::const_buffer, 2> buffers, IoHandler handler) override {
    asio::async_write(socket_, buffers, std::move(handler));
  }
  std::string Describe() const override { return "plain"; }

 private:
  tcp::socket socket_;
};

// Why a TLS operation failed, in words an operator can act on.
std::string ExplainTls(const boost::system::error_code& ec, SSL* ssl, bool handshake) {
  if (ec == asio::error::eof || ec == ssl::error::stream_truncated) {
    return handshake ? "the peer closed the connection during the TLS handshake (it does not "
                       "speak TLS, or it refused this node's certificate)"
                     : "the peer closed the connection without a TLS close_notify";
  }
  if (ec.category() != asio::error::get_ssl_category()) return ec.message();
  const unsigned long code = static_cast<unsigned long>(ec.value());
  const char* reason_text = ERR_reason_error_string(code);
  std::string text = reason_text ? reason_text : ec.message();
  switch (ERR_GET_REASON(code)) {
    case SSL_R_CERTIFICATE_VERIFY_FAILED: {
      const long result = SSL_get_verify_result(ssl);
      text += std::string(": the peer's certificate ") +
              (result == X509_V_ERR_HOSTNAME_MISMATCH || result == X509_V_ERR_IP_ADDRESS_MISMATCH
                   ? "does not name the host connected to"
                   : "is not trusted") +
              " (" + X509_verify_cert_error_string(result) + "; checked against --tls-ca)";
      break;
    }
    case SSL_R_WRONG_VERSION_NUMBER:
    case SSL_R_UNKNOWN_PROTOCOL:
    case SSL_R_HTTP_REQUEST:
    case SSL_R_PACKET_LENGTH_TOO_LONG:
    case SSL_R_RECORD_LENGTH_MISMATCH:
      text += " (the peer does not speak TLS: enable --tls-* on both sides, or on neither)";
      break;
    case SSL_R_TLSV1_ALERT_UNKNOWN_CA:
    case SSL_R_SSLV3_ALERT_BAD_CERTIFICATE:
    case SSL_R_SSLV3_ALERT_CERTIFICATE_EXPIRED:
    case SSL_R_SSLV3_ALERT_CERTIFICATE_UNKNOWN:
    case SSL_R_TLSV13_ALERT_CERTIFICATE_REQUIRED:
    case SSL_R_PEER_DID_NOT_RETURN_A_CERTIFICATE:
      text +=
          " (the peer refused this node's certificate, or this node has none: check "
          "--tls-cert and the peer's --tls-ca)";
      break;
    default:
      break;
  }
  return text;
}

class TlsStream final : public Stream {
 public:
  TlsStream(tcp::socket socket, std::shared_ptr<TlsContext> tls, ssl::context& context,
            StreamSide side, std::string host)
      : tls_(std::move(tls)),
        stream_(std::move(socket), context),
        side_(side),
        host_(std::move(host)) {}

  tcp::socket& socket() override { return stream_.next_layer(); }
  bool tls() const override { return true; }

  void Handshake(std::function<void(const Status&)> done) override {
    SSL* native = stream_.native_handle();
    if (side_ == StreamSide::kConnected && !host_.empty()) {
      boost::system::error_code not_ip;
      asio::ip::make_address(host_, not_ip);
      if (not_ip) SSL_set_tlsext_host_name(native, host_.c_str());  // SNI: DNS names only
      if (tls_->verify_host()) {
        X509_VERIFY_PARAM* param = SSL_get0_param(native);
        if (!not_ip) {
          X509_VERIFY_PARAM_set1_ip_asc(param, host_.c_str());
        } else {
          X509_VERIFY_PARAM_set_hostflags(param, X509_CHECK_FLAG_NO_PARTIAL_WILDCARDS);
          X509_VERIFY_PARAM_set1_host(param, host_.c_str(), 0);
        }
      }
    }
    stream_.async_handshake(
        side_ == StreamSide::kAccepted ? ssl::stream_base::server : ssl::stream_base::client,
        [this, done = std::move(done)](const boost::system::error_code& ec) {
          if (!ec) return done(Status::Ok());
          done(Status::Error("TLS handshake failed: " +
                             ExplainTls(ec, stream_.native_handle(), /*handshake=*/true)));
        });
  }

  void ReadSome(asio::mutable_buffer buffer, IoHandler handler) override {
    stream_.async_read_some(buffer, std::move(handler));
  }
  void Write(std::array<asio::const_buffer, 2> buffers, IoHandler handler) override {
    asio::async_write(stream_, buffers, std::move(handler));
  }
  std::string Describe() const override {
    return std::string(SSL_get_version(stream_.native_handle())) + " " +
           SSL_get_cipher_name(stream_.native_handle());
  }
  std::string PeerCommonName() const override {
    X509* cert = SSL_get1_peer_certificate(stream_.native_handle());
    if (!cert) return "";
    char cn[256] = {0};
    const int n = X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, cn, sizeof(cn));
    X509_free(cert);
    return n > 0 ? std::string(cn, static_cast<size_t>(n)) : "";
  }
  bool IsEndOfStream(const boost::system::error_code& ec) const override {
    return ec == asio::error::eof || ec == ssl::error::stream_truncated;
  }
  std::string Explain(const boost::system::error_code& ec) const override {
    return ExplainTls(ec, stream_.native_handle(),
                      /*handshake=*/false);
  }

 private:
  const std::shared_ptr<TlsContext> tls_;  // declared first: outlives stream_
  // mutable: native_handle() is not const; only the strand touches it.
  mutable ssl::stream<tcp::socket> stream_;
  const StreamSide side_;
  const std::string host_;
};

}  // namespace

bool Stream::IsEndOfStream(const boost::system::error_code& ec) const {
  return ec == asio::error::eof;
}

std::unique_ptr<Stream> MakeStream(tcp::socket socket, const std::shared_ptr<TlsContext>& tls,
                                   StreamSide side, const std::string& host) {
  if (!tls) return std::make_unique<PlainStream>(std::move(socket));
  ssl::context* context = side == StreamSide::kAccepted ? tls->accepting() : tls->connecting();
  CHECK(context) << "TLS context not loaded for "
                 << (side == StreamSide::kAccepted ? "accepting" : "connecting");
  return std::make_unique<TlsStream>(std::move(socket), tls, *context, side, host);
}

bool LooksLikeTls(const char* data, size_t size) {
  if (size < 3) return false;
  const auto type = static_cast<unsigned char>(data[0]);
  const auto major = static_cast<unsigned char>(data[1]);
  const auto minor = static_cast<unsigned char>(data[2]);
  return (type == 0x16 || type == 0x15) && major == 0x03 && minor <= 0x04;
}

}  // namespace dslam::common
