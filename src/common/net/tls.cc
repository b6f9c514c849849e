#include "common/net/tls.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include <boost/asio/ssl/context.hpp>

#include "common/core/logging.h"

namespace dslam::common {
namespace {

constexpr const char* kModule = "tls";
namespace ssl = boost::asio::ssl;

// The reasons in OpenSSL's error queue (emptied), e.g. "no start line".
std::string OpenSslErrors() {
  std::string out;
  while (const unsigned long e = ERR_get_error()) {
    const char* reason = ERR_reason_error_string(e);
    char buffer[256];
    if (!reason) {
      ERR_error_string_n(e, buffer, sizeof(buffer));
      reason = buffer;
    }
    if (out.find(reason) != std::string::npos) continue;
    if (!out.empty()) out += "; ";
    out += reason;
  }
  return out.empty() ? "unknown OpenSSL error" : out;
}

Status CheckReadable(const char* flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return Status::Error("cannot read " + std::string(flag) + " '" + path +
                         "': " + std::strerror(errno));
  return Status::Ok();
}

// Never prompts for a pass phrase: an encrypted key fails to load.
int NoPassword(char*, int, int, void*) { return 0; }

std::string Subject(const X509* cert) {
  char name[512];
  X509_NAME_oneline(X509_get_subject_name(cert), name, sizeof(name));
  return name;
}

Status CheckValidity(const X509* cert, const std::string& path) {
  if (X509_cmp_current_time(X509_get0_notBefore(cert)) > 0)
    return Status::Error("certificate '" + path + "' (" + Subject(cert) + ") is not valid yet");
  if (X509_cmp_current_time(X509_get0_notAfter(cert)) < 0)
    return Status::Error("certificate '" + path + "' (" + Subject(cert) + ") has expired");
  return Status::Ok();
}

// This node's certificate chain and private key.
Status UseCertificate(SSL_CTX* ctx, const TlsOptions& options) {
  DSLAM_RETURN_IF_ERROR(CheckReadable("--tls-cert", options.cert_file));
  DSLAM_RETURN_IF_ERROR(CheckReadable("--tls-key", options.key_file));
  ERR_clear_error();
  if (SSL_CTX_use_certificate_chain_file(ctx, options.cert_file.c_str()) != 1)
    return Status::Error("--tls-cert '" + options.cert_file +
                         "' is not a PEM certificate: " + OpenSslErrors());
  const X509* cert = SSL_CTX_get0_certificate(ctx);
  DSLAM_RETURN_IF_ERROR(CheckValidity(cert, options.cert_file));
  BIO* file = BIO_new_file(options.key_file.c_str(), "r");
  EVP_PKEY* key = file ? PEM_read_bio_PrivateKey(file, nullptr, NoPassword, nullptr) : nullptr;
  BIO_free(file);
  if (!key)
    return Status::Error(
        "--tls-key '" + options.key_file +
        "' is not a usable PEM private key (it must be unencrypted): " + OpenSslErrors());
  const bool used = SSL_CTX_use_PrivateKey(ctx, key) == 1;
  EVP_PKEY_free(key);
  if (!used || SSL_CTX_check_private_key(ctx) != 1)
    return Status::Error("--tls-key '" + options.key_file + "' does not belong to --tls-cert '" +
                         options.cert_file + "': " + OpenSslErrors());
  return Status::Ok();
}

Status UseCa(SSL_CTX* ctx, const std::string& path) {
  DSLAM_RETURN_IF_ERROR(CheckReadable("--tls-ca", path));
  ERR_clear_error();
  if (SSL_CTX_load_verify_locations(ctx, path.c_str(), nullptr) != 1)
    return Status::Error("--tls-ca '" + path + "' holds no PEM CA certificate: " + OpenSslErrors());
  return Status::Ok();
}

// Does our own certificate chain to the CA we check peers against? If not, peers that use
// the same CA will refuse it: worth a warning (mixed CAs are legitimate, so not an error).
void WarnIfNotSignedByCa(SSL_CTX* ctx, const TlsOptions& options) {
  X509* cert = SSL_CTX_get0_certificate(ctx);
  STACK_OF(X509)* chain = nullptr;
  SSL_CTX_get0_chain_certs(ctx, &chain);
  X509_STORE_CTX* verify = X509_STORE_CTX_new();
  if (!verify) return;
  if (X509_STORE_CTX_init(verify, SSL_CTX_get_cert_store(ctx), cert, chain) == 1 &&
      X509_verify_cert(verify) != 1) {
    DSLAM_LOG(WARNING, kModule) << "--tls-cert '" << options.cert_file << "' does not verify "
                                << "against --tls-ca '" << options.ca_file << "' ("
                                << X509_verify_cert_error_string(X509_STORE_CTX_get_error(verify))
                                << "): peers that use this CA will refuse this node";
  }
  X509_STORE_CTX_free(verify);
  ERR_clear_error();
}

// Boost's context constructor throws when OpenSSL cannot make one: turned into a Status here.
Result<std::unique_ptr<ssl::context>> NewContext(ssl::context::method method,
                                                 ssl::verify_mode verify) {
  std::unique_ptr<ssl::context> context;
  try {
    context = std::make_unique<ssl::context>(method);
  } catch (const boost::system::system_error& e) {
    return Status::Error(std::string("cannot create a TLS context: ") + e.what());
  }
  boost::system::error_code ec;
  context->set_options(ssl::context::default_workarounds | ssl::context::no_compression |
                           ssl::context::single_dh_use,
                       ec);
  if (!ec) context->set_verify_mode(verify, ec);
  if (ec || SSL_CTX_set_min_proto_version(context->native_handle(), TLS1_2_VERSION) != 1)
    return Status::Error("cannot set up the TLS context: " + (ec ? ec.message() : OpenSslErrors()));
  return context;
}

}  // namespace

TlsContext::~TlsContext() = default;

Result<std::shared_ptr<TlsContext>> TlsContext::Load(const TlsOptions& options, TlsUse use) {
  const bool accept = use != TlsUse::kConnect;
  const bool connect = use != TlsUse::kAccept;
  const bool has_cert = !options.cert_file.empty(), has_key = !options.key_file.empty();
  if (has_cert != has_key)
    return Status::Error(has_cert ? "--tls-cert needs --tls-key (its private key)"
                                  : "--tls-key needs --tls-cert (its certificate)");
  if (accept && !has_cert)
    return Status::Error(
        "TLS needs --tls-cert and --tls-key: this node accepts connections "
        "and presents its certificate");
  if (connect && options.ca_file.empty())
    return Status::Error(
        "TLS needs --tls-ca: this node connects and checks the server's "
        "certificate against it");
  std::shared_ptr<TlsContext> tls(new TlsContext());
  tls->verify_host_ = options.verify_host;
  if (accept) {
    // With a CA, clients must present a certificate it signed (mutual TLS).
    auto context =
        NewContext(ssl::context::tls_server,
                   options.ca_file.empty() ? ssl::verify_none
                                           : ssl::verify_peer | ssl::verify_fail_if_no_peer_cert);
    if (!context.ok()) return context.status();
    tls->accepting_ = std::move(context).value();
    SSL_CTX* ctx = tls->accepting_->native_handle();
    DSLAM_RETURN_IF_ERROR(UseCertificate(ctx, options));
    if (!options.ca_file.empty()) {
      DSLAM_RETURN_IF_ERROR(UseCa(ctx, options.ca_file));
      WarnIfNotSignedByCa(ctx, options);
    }
  }
  if (connect) {
    auto context = NewContext(ssl::context::tls_client, ssl::verify_peer);
    if (!context.ok()) return context.status();
    tls->connecting_ = std::move(context).value();
    SSL_CTX* ctx = tls->connecting_->native_handle();
    if (has_cert) DSLAM_RETURN_IF_ERROR(UseCertificate(ctx, options));
    DSLAM_RETURN_IF_ERROR(UseCa(ctx, options.ca_file));
    if (has_cert && !accept) WarnIfNotSignedByCa(ctx, options);
  }
  SSL_CTX* any = accept ? tls->accepting_->native_handle() : tls->connecting_->native_handle();
  const X509* own = SSL_CTX_get0_certificate(any);
  tls->summary_ = own ? "certificate " + Subject(own) : "no certificate of its own";
  if (!options.ca_file.empty()) {
    tls->summary_ += std::string(", peers' certificates checked against '") + options.ca_file +
                     "'" + (accept ? " (accepted peers must present one)" : "");
  } else {
    tls->summary_ += ", accepted peers present no certificate";
  }
  if (connect && options.verify_host) tls->summary_ += ", server host names checked";
  return tls;
}

std::string NodeCertificateName(uint32_t node) { return "enode-" + std::to_string(node); }

}  // namespace dslam::common
