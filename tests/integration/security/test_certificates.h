// Throwaway certificates for the TLS tests, made with the OpenSSL C API (EVP_PKEY / X509;
// no `openssl` binary needed): a self-signed CA and leaf certificates it signs, written as
// PEM files into a folder. EC P-256 keys, SHA-256 signatures.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace dslam::common::testing {

struct LeafFiles {
  std::string cert;  // PEM certificate
  std::string key;   // PEM private key (unencrypted)
};

struct LeafSpec {
  // subjectAltName entries ("IP:127.0.0.1", "DNS:localhost").
  std::vector<std::string> subject_alt_names = {"IP:127.0.0.1", "DNS:localhost"};
  long valid_from_s = -3600;    // relative to now
  long valid_to_s = 24 * 3600;  // relative to now
  std::string key_passphrase;   // non-empty: the key file is encrypted (AES-256-CBC)
};

class TestCertificates {
 public:
  // Files go into `dir` (created).
  explicit TestCertificates(std::string dir);
  ~TestCertificates();
  TestCertificates(const TestCertificates&) = delete;
  TestCertificates& operator=(const TestCertificates&) = delete;

  // A self-signed CA named `name`; returns its certificate file `dir/<name>.pem`.
  std::string MakeCa(const std::string& name);
  // A certificate for `name` (CN) signed by the CA `ca` (made by MakeCa):
  // `dir/<name>.pem` and `dir/<name>.key`.
  LeafFiles MakeLeaf(const std::string& ca, const std::string& name, const LeafSpec& spec = {});
  // Writes `text` to `dir/<file>` and returns the path.
  std::string WriteFile(const std::string& file, const std::string& text) const;
  const std::string& dir() const { return dir_; }

 private:
  struct Authority;
  std::string dir_;
  std::map<std::string, std::unique_ptr<Authority>> cas_;
  long next_serial_ = 1;
};

}  // namespace dslam::common::testing
