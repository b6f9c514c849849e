// Optional TLS for every link (docs/faults.md, "TLS"): the OpenSSL contexts a node uses to
// accept (it presents its certificate; with a CA it also requires and checks the peer's) and
// to connect (it checks the server's certificate against the CA and presents its own when
// the server asks). Loaded once at start-up from PEM files; a missing, unreadable or invalid
// file, a key that does not belong to the certificate, or an expired certificate is an error
// that names the file. Connections use the contexts through common/net/stream.h.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/core/status.h"

namespace boost::asio::ssl {
class context;
}  // namespace boost::asio::ssl

namespace dslam::common {

// The --tls-* flags. All empty: plain TCP.
struct TlsOptions {
  std::string cert_file;  // PEM: this node's certificate (then any intermediates)
  std::string key_file;   // PEM: its private key (unencrypted)
  std::string ca_file;    // PEM: the CA certificate(s) peers' certificates must chain to
  // Connecting side: the server's certificate must also name the host connected to
  // (subjectAltName DNS or IP entry, or a DNS common name).
  bool verify_host = false;

  bool enabled() const { return !cert_file.empty() || !key_file.empty() || !ca_file.empty(); }
};

// The subject common name of node `node`'s certificate, "enode-<node>": with mutual TLS an
// accepting node lets a peer claim only the node id its certificate names.
std::string NodeCertificateName(uint32_t node);

// What a node does with TLS: accept (mnode), connect, or both (enode: the mnode link and
// outgoing merge links connect, the merge listener accepts).
//   accept: needs cert_file + key_file; with ca_file, peers must present a certificate
//           signed by it (mutual TLS).
//   connect: needs ca_file; with cert_file + key_file, they are presented when asked.
enum class TlsUse { kAccept, kConnect, kAcceptAndConnect };

class TlsContext {
 public:
  // Checks the combination of files for `use` and loads them.
  static Result<std::shared_ptr<TlsContext>> Load(const TlsOptions& options, TlsUse use);
  ~TlsContext();
  TlsContext(const TlsContext&) = delete;
  TlsContext& operator=(const TlsContext&) = delete;

  // nullptr when not loaded for that use.
  boost::asio::ssl::context* accepting() const { return accepting_.get(); }
  boost::asio::ssl::context* connecting() const { return connecting_.get(); }
  bool verify_host() const { return verify_host_; }
  // For the start-up log line, e.g. "certificate CN=mnode, peers checked against ca.pem".
  const std::string& summary() const { return summary_; }

 private:
  TlsContext() = default;
  std::unique_ptr<boost::asio::ssl::context> accepting_, connecting_;
  bool verify_host_ = false;
  std::string summary_;
};

}  // namespace dslam::common
