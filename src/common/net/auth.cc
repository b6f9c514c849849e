#include "common/net/auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

#include <fstream>
#include <sstream>

#include "common/core/logging.h"

namespace dslam::common {
namespace {

void AppendU32(uint32_t v, std::string* out) {
  for (int shift = 24; shift >= 0; shift -= 8) out->push_back(static_cast<char>((v >> shift) & 0xff));
}

std::string Transcript(const char* label, uint32_t a, uint32_t b, std::string_view nonce_1,
                       std::string_view nonce_2) {
  std::string data(label);
  data.push_back('\0');
  AppendU32(a, &data);
  AppendU32(b, &data);
  data.append(nonce_1);
  data.append(nonce_2);
  return data;
}

}  // namespace

Result<std::string> LoadKeyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error("cannot read key file '" + path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string key = buffer.str();
  while (!key.empty() && (key.back() == '\n' || key.back() == '\r' || key.back() == ' ' ||
                          key.back() == '\t'))
    key.pop_back();
  if (key.size() < kMinKeyBytes)
    return Status::Error("key file '" + path + "' holds " + std::to_string(key.size()) +
                         " bytes; at least " + std::to_string(kMinKeyBytes) + " are needed");
  return key;
}

std::string HmacSha256(std::string_view key, std::string_view data) {
  unsigned char mac[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  const unsigned char* result =
      HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()),
           reinterpret_cast<const unsigned char*>(data.data()), data.size(), mac, &length);
  CHECK(result != nullptr && length == kAuthMacBytes) << "HMAC-SHA256 failed";
  return std::string(reinterpret_cast<const char*>(mac), length);
}

std::string RandomNonce() {
  std::string nonce(kAuthNonceBytes, '\0');
  CHECK_EQ(RAND_bytes(reinterpret_cast<unsigned char*>(nonce.data()), static_cast<int>(nonce.size())),
           1)
      << "OpenSSL RAND_bytes failed";
  return nonce;
}

bool MacEqual(std::string_view a, std::string_view b) {
  return a.size() == b.size() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

std::string ClientMac(std::string_view key, uint32_t node_id, NodeRole role,
                      std::string_view client_nonce, std::string_view server_nonce) {
  return HmacSha256(key, Transcript("dslam-auth-client-v1", node_id, static_cast<uint32_t>(role),
                                    client_nonce, server_nonce));
}

std::string ServerProof(std::string_view key, uint32_t server_node, uint32_t client_node,
                        std::string_view client_nonce, std::string_view server_nonce) {
  return HmacSha256(key, Transcript("dslam-auth-server-v1", server_node, client_node,
                                    client_nonce, server_nonce));
}

}  // namespace dslam::common
