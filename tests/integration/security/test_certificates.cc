#include "test_certificates.h"

#include <openssl/bio.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/obj_mac.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <filesystem>
#include <fstream>

#include <glog/logging.h>

namespace dslam::common::testing {
namespace {

struct KeyFree {
  void operator()(EVP_PKEY* key) const { EVP_PKEY_free(key); }
};
struct CertFree {
  void operator()(X509* cert) const { X509_free(cert); }
};
using KeyPtr = std::unique_ptr<EVP_PKEY, KeyFree>;
using CertPtr = std::unique_ptr<X509, CertFree>;

std::string Errors() {
  char buffer[256];
  ERR_error_string_n(ERR_get_error(), buffer, sizeof(buffer));
  return buffer;
}

KeyPtr NewKey() {
  EVP_PKEY_CTX* ctx = EVP_PKEY_CTX_new_id(EVP_PKEY_EC, nullptr);
  CHECK(ctx);
  EVP_PKEY* key = nullptr;
  CHECK_EQ(EVP_PKEY_keygen_init(ctx), 1) << Errors();
  CHECK_EQ(EVP_PKEY_CTX_set_ec_paramgen_curve_nid(ctx, NID_X9_62_prime256v1), 1) << Errors();
  CHECK_EQ(EVP_PKEY_keygen(ctx, &key), 1) << Errors();
  EVP_PKEY_CTX_free(ctx);
  return KeyPtr(key);
}

void AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  CHECK(ext) << "extension " << OBJ_nid2sn(nid) << "=" << value << ": " << Errors();
  CHECK_EQ(X509_add_ext(cert, ext, -1), 1);
  X509_EXTENSION_free(ext);
}

// A certificate for `key` named `cn`; self-signed when `issuer` is null.
CertPtr NewCertificate(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key,
                       long serial, long from_s, long to_s) {
  CertPtr cert(X509_new());
  CHECK(cert);
  X509_set_version(cert.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(cert.get()), serial);
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), from_s);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), to_s);
  X509_set_pubkey(cert.get(), key);
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("dslam tests"), -1, -1, 0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509* signer = issuer ? issuer : cert.get();
  X509_set_issuer_name(cert.get(), X509_get_subject_name(signer));
  AddExtension(cert.get(), signer, NID_subject_key_identifier, "hash");
  AddExtension(cert.get(), signer, NID_authority_key_identifier, "keyid:always");
  return cert;
}

void Sign(X509* cert, EVP_PKEY* key) {
  CHECK_GT(X509_sign(cert, key, EVP_sha256()), 0) << Errors();
}

void WritePem(const std::string& path, X509* cert) {
  BIO* out = BIO_new_file(path.c_str(), "w");
  CHECK(out) << path;
  CHECK_EQ(PEM_write_bio_X509(out, cert), 1);
  BIO_free(out);
}

void WriteKey(const std::string& path, EVP_PKEY* key, const std::string& passphrase) {
  BIO* out = BIO_new_file(path.c_str(), "w");
  CHECK(out) << path;
  const EVP_CIPHER* cipher = passphrase.empty() ? nullptr : EVP_aes_256_cbc();
  char* pass = passphrase.empty() ? nullptr : const_cast<char*>(passphrase.c_str());
  CHECK_EQ(PEM_write_bio_PKCS8PrivateKey(out, key, cipher, pass,
                                         static_cast<int>(passphrase.size()), nullptr, nullptr),
           1);
  BIO_free(out);
}

}  // namespace

struct TestCertificates::Authority {
  KeyPtr key;
  CertPtr cert;
};

TestCertificates::TestCertificates(std::string dir) : dir_(std::move(dir)) {
  std::filesystem::create_directories(dir_);
}

TestCertificates::~TestCertificates() = default;

std::string TestCertificates::MakeCa(const std::string& name) {
  auto ca = std::make_unique<Authority>();
  ca->key = NewKey();
  ca->cert =
      NewCertificate(name, ca->key.get(), nullptr, nullptr, next_serial_++, -3600, 30L * 24 * 3600);
  AddExtension(ca->cert.get(), ca->cert.get(), NID_basic_constraints, "critical,CA:TRUE");
  AddExtension(ca->cert.get(), ca->cert.get(), NID_key_usage, "critical,keyCertSign,cRLSign");
  Sign(ca->cert.get(), ca->key.get());
  const std::string path = dir_ + "/" + name + ".pem";
  WritePem(path, ca->cert.get());
  cas_[name] = std::move(ca);
  return path;
}

LeafFiles TestCertificates::MakeLeaf(const std::string& ca_name, const std::string& name,
                                     const LeafSpec& spec) {
  const auto it = cas_.find(ca_name);
  CHECK(it != cas_.end()) << "no CA " << ca_name;
  const Authority& ca = *it->second;
  KeyPtr key = NewKey();
  CertPtr cert = NewCertificate(name, key.get(), ca.cert.get(), ca.key.get(), next_serial_++,
                                spec.valid_from_s, spec.valid_to_s);
  AddExtension(cert.get(), ca.cert.get(), NID_basic_constraints, "critical,CA:FALSE");
  AddExtension(cert.get(), ca.cert.get(), NID_key_usage, "critical,digitalSignature");
  AddExtension(cert.get(), ca.cert.get(), NID_ext_key_usage, "serverAuth,clientAuth");
  if (!spec.subject_alt_names.empty()) {
    std::string san;
    for (const std::string& entry : spec.subject_alt_names) san += (san.empty() ? "" : ",") + entry;
    AddExtension(cert.get(), ca.cert.get(), NID_subject_alt_name, san);
  }
  Sign(cert.get(), ca.key.get());
  LeafFiles files{dir_ + "/" + name + ".pem", dir_ + "/" + name + ".key"};
  WritePem(files.cert, cert.get());
  WriteKey(files.key, key.get(), spec.key_passphrase);
  return files;
}

std::string TestCertificates::WriteFile(const std::string& file, const std::string& text) const {
  const std::string path = dir_ + "/" + file;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace dslam::common::testing
