// Shared-key authentication of the handshake (docs/protocol.md, "Authentication"):
// HMAC-SHA256 (OpenSSL) over a fixed label, the claimed node id and role, and a fresh nonce
// from each side, so a recorded handshake cannot be replayed and a node id cannot be
// swapped without the key. Pure functions; unit-tested against RFC 4231.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/core/status.h"
#include "common/wire/messages.h"

namespace dslam::common {

inline constexpr size_t kMinKeyBytes = 16;

// Reads a key file: its bytes with trailing whitespace (newlines) removed; at least
// kMinKeyBytes remain or it is an error. The file should be readable by its owner only.
Result<std::string> LoadKeyFile(const std::string& path);

std::string HmacSha256(std::string_view key, std::string_view data);
// kAuthNonceBytes from the OpenSSL CSPRNG (CHECKs that it is seeded).
std::string RandomNonce();
// Constant-time comparison (CRYPTO_memcmp); false when the sizes differ.
bool MacEqual(std::string_view a, std::string_view b);

// What the connecting side proves: it knows the key, is `node_id` with `role`, and answers
// this server nonce.
std::string ClientMac(std::string_view key, uint32_t node_id, NodeRole role,
                      std::string_view client_nonce, std::string_view server_nonce);
// What the accepting side proves back (mutual authentication).
std::string ServerProof(std::string_view key, uint32_t server_node, uint32_t client_node,
                        std::string_view client_nonce, std::string_view server_nonce);

}  // namespace dslam::common
