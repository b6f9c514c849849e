// HMAC-SHA256 against RFC 4231, key files, the token bucket and the outbox bounds.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "common/net/auth.h"
#include "common/net/outbox.h"
#include "common/net/rate_limiter.h"

namespace dslam::common {
namespace {

std::string Hex(const std::string& s) {
  std::string out;
  char b[3];
  for (unsigned char c : s) std::snprintf(b, sizeof(b), "%02x", c), out += b;
  return out;
}

TEST(Auth, HmacSha256MatchesRfc4231Case2) {
  EXPECT_EQ(Hex(HmacSha256("Jefe", "what do ya want for nothing?")),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(Auth, MacBindsNodeIdAndBothNonces) {
  const std::string key = "k-0123456789abcdef", a = RandomNonce(), b = RandomNonce();
  EXPECT_NE(a, b);
  const std::string mac = ClientMac(key, 1, NodeRole::kEnode, a, b);
  EXPECT_TRUE(MacEqual(mac, ClientMac(key, 1, NodeRole::kEnode, a, b)));
  EXPECT_FALSE(MacEqual(mac, ClientMac(key, 2, NodeRole::kEnode, a, b)));
  EXPECT_FALSE(MacEqual(mac, ClientMac(key, 1, NodeRole::kEnode, a, RandomNonce())));
  EXPECT_FALSE(MacEqual(mac, ClientMac(key + "x", 1, NodeRole::kEnode, a, b)));
  EXPECT_FALSE(MacEqual(mac, ServerProof(key, 1, 1, a, b)));
}

TEST(Auth, KeyFileIsTrimmedAndMustBeLongEnough) {
  const std::string path = ::testing::TempDir() + "/dslam_auth_key";
  { std::ofstream(path) << "0123456789abcdef\n"; }
  auto key = LoadKeyFile(path);
  ASSERT_TRUE(key.ok()) << key.message();
  EXPECT_EQ(*key, "0123456789abcdef");
  { std::ofstream(path) << "short\n"; }
  EXPECT_FALSE(LoadKeyFile(path).ok());
  EXPECT_FALSE(LoadKeyFile(path + ".missing").ok());
  std::remove(path.c_str());
}

TEST(RateLimiter, TokenBucketRefills) {
  const auto t0 = TokenBucket::Clock::now();
  TokenBucket bucket(10, 5, t0);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(bucket.Take(t0));
  EXPECT_FALSE(bucket.Take(t0));
  EXPECT_TRUE(bucket.Take(t0 + std::chrono::milliseconds(100)));
  EXPECT_FALSE(bucket.Take(t0 + std::chrono::milliseconds(100)));
  EXPECT_TRUE(TokenBucket(0, 0, t0).Take(t0));  // disabled
}

TEST(Outbox, CumulativeAckCoalescingAndBounds) {
  Outbox outbox({3, 1000});
  auto msg = [](uint64_t seq, size_t bytes, uint64_t key = 0) {
    return OutgoingMessage{std::string(bytes, 'x'), Priority::kBulk, seq, "m", key};
  };
  EXPECT_TRUE(outbox.Add(msg(1, 100)));
  EXPECT_TRUE(outbox.Add(msg(2, 100, 7)));
  EXPECT_TRUE(outbox.Add(msg(3, 100)));
  EXPECT_FALSE(outbox.Add(msg(4, 100)));    // 3 messages max
  EXPECT_TRUE(outbox.Add(msg(5, 100, 7)));  // replaces #2
  EXPECT_EQ(outbox.size(), 3u);
  EXPECT_EQ(outbox.Ack(3), 2u);
  ASSERT_EQ(outbox.Backlog().size(), 1u);
  EXPECT_EQ(outbox.Backlog()[0].sequence, 5u);
  EXPECT_FALSE(outbox.Add(msg(6, 901)));  // bytes
  EXPECT_EQ(outbox.bytes(), 100u);
}

}  // namespace
}  // namespace dslam::common
