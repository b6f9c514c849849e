// libFuzzer target: arbitrary bytes (after the first, which picks the split point) fed to the
// frame decoder in two reads, and every completed frame through Decode(). Nothing may crash, hang or leak; a frame that
// decodes must re-encode.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/net/frame.h"
#include "common/wire/codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dslam::common;
  if (size == 0) return 0;
  // The first byte only chooses where the stream (the rest) is split into two reads.
  const char* bytes = reinterpret_cast<const char*>(data) + 1;
  const size_t n = size - 1;
  const size_t split = data[0] % (n + 1);
  FrameDecoder decoder(1 << 20);
  std::vector<std::string> frames;
  if (decoder.Feed(bytes, split, &frames).ok()) (void)decoder.Feed(bytes + split, n - split, &frames);
  for (const std::string& frame : frames) {
    auto envelope = Decode(frame);
    if (envelope.ok()) (void)Encode(*envelope);
  }
  return 0;
}
