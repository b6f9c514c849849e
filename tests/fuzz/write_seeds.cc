// Seed corpora for the libFuzzer targets, so that fuzzing starts from valid input and
// mutates from there: write_seeds DIR writes DIR/frame_decoder (a split byte, then wire
// frames of every map and handshake message) and DIR/message (a type byte, then the
// serialized protobuf message, as tests/fuzz/message_fuzz.cc reads them).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "fuzz_seeds.h"

namespace {

void WriteAll(const std::filesystem::path& dir, const std::vector<std::string>& seeds) {
  std::filesystem::create_directories(dir);
  for (size_t n = 0; n < seeds.size(); ++n)
    std::ofstream(dir / ("seed" + std::to_string(n)), std::ios::binary) << seeds[n];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_seeds DIR\n";
    return 2;
  }
  const auto frames = dslam::common::testing::FrameDecoderSeeds();
  const auto messages = dslam::common::testing::MessageSeeds();
  if (!frames.ok() || !messages.ok()) {
    std::cerr << (frames.ok() ? messages.message() : frames.message()) << "\n";
    return 1;
  }
  WriteAll(std::filesystem::path(argv[1]) / "frame_decoder", *frames);
  WriteAll(std::filesystem::path(argv[1]) / "message", *messages);
  std::cout << "seed corpora in " << argv[1] << "\n";
  return 0;
}
