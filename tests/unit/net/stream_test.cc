// The plain side's recognition of a TLS peer (common/net/stream.h): TLS handshake and alert
// records are recognised, and no frame header a dslam peer can send (length <= the largest
// frame cap) looks like one.
#include <gtest/gtest.h>

#include "common/net/frame.h"
#include "common/net/stream.h"

namespace dslam::common {
namespace {

TEST(LooksLikeTls, HandshakeAndAlertRecords) {
  EXPECT_TRUE(LooksLikeTls("\x16\x03\x01\x02\x00", 5));  // ClientHello, record version 1.0
  EXPECT_TRUE(LooksLikeTls("\x16\x03\x03", 3));          // TLS 1.2 record
  EXPECT_TRUE(LooksLikeTls("\x15\x03\x03\x00\x02", 5));  // alert
  EXPECT_FALSE(LooksLikeTls("\x16\x03", 2));             // too short to tell
  EXPECT_FALSE(LooksLikeTls("\x17\x03\x03", 3));         // application data: not a first record
  EXPECT_FALSE(LooksLikeTls("\x16\x02\x00", 3));
  EXPECT_FALSE(LooksLikeTls("\x16\x03\x05", 3));
}

TEST(LooksLikeTls, NoValidFrameHeaderLooksLikeTls) {
  for (const size_t length :
       {size_t{1}, size_t{0x30}, size_t{64} << 10, kDefaultMaxFrameBytes, size_t{0x15000000} - 1}) {
    std::string header;
    AppendFrameHeader(length, &header);
    EXPECT_FALSE(LooksLikeTls(header.data(), header.size())) << length;
  }
  EXPECT_LT(kDefaultMaxFrameBytes, size_t{0x15000000});
}

}  // namespace
}  // namespace dslam::common
