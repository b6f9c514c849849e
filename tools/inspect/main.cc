// dslam-inspect: pictures of saved keyframes (enode --dump-keyframes DIR). See docs/viewer.md.
//   dslam-inspect --keyframe K.dkf --out k.png          image | inverse depth | variance
//   dslam-inspect --pair A.dkf,B.dkf --out pair.png     matches, RANSAC inliers / outliers
//   dslam-inspect --merge mnode/events.jsonl --keyframes D1,D2 --out DIR
//                                                        both of the first merge's strongest pair
#include <filesystem>
#include <iostream>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "common/wire/keyframe_file.h"
#include "inspect/keyframe_inspect.h"
#include "inspect/merge_pairs.h"

namespace fs = std::filesystem;
using namespace dslam;

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

bool Write(const std::string& path, const cv::Mat& image) {
  std::error_code ec;
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path(), ec);
  if (!cv::imwrite(path, image)) {
    std::cerr << "dslam-inspect: cannot write " << path << "\n";
    return false;
  }
  std::cout << "wrote " << path << "\n";
  return true;
}

int Fail(const std::string& message) {
  std::cerr << "dslam-inspect: " << message << "\n";
  return 1;
}

int Pair(const common::Keyframe& a, const common::Keyframe& b, const std::string& out) {
  auto pair = tools::InspectPair(a, b);
  if (!pair.ok()) return Fail(pair.message());
  std::cout << a.id.ToString() << " -> " << b.id.ToString() << ": " << pair->matches << " matches, "
            << (pair->ransac_ok ? std::to_string(pair->inliers) + " RANSAC inliers"
                                : "RANSAC failed: " + pair->ransac_message)
            << "\n";
  return Write(out, pair->image) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  common::InitLogging(argv[0]);
  std::string keyframe, pair, merge, keyframe_dirs, out;
  int merge_index = 1;
  common::FlagParser flags(
      "dslam-inspect",
      "Pictures of keyframes saved by enode --dump-keyframes DIR (files *.dkf). One of:\n"
      "  --keyframe K.dkf: the grey image | inverse depth | variance side by side (pseudo\n"
      "    colour, blue = low, red = high over the 2nd..98th percentile; black = no depth).\n"
      "  --pair A.dkf,B.dkf: A's features matched to B's (ratio test), RANSAC Sim(3) on their 3D\n"
      "    points; inliers green, outliers red.\n"
      "  --merge events.jsonl --keyframes DIR1,DIR2: the keyframe pair behind a merge of the\n"
      "    mnode's event log (most inliers), looked up in the dump folders; writes\n"
      "    OUT/merge_pair.png and OUT/keyframe_<id>.png for both keyframes.\n"
      "Exit codes: 0 ok, 1 error (missing, truncated or foreign file, no merge, ...).");
  flags.Add("keyframe", &keyframe, "one keyframe file");
  flags.Add("pair", &pair, "two keyframe files, comma separated");
  flags.Add("merge", &merge, "the mnode's events.jsonl");
  flags.Add("merge-index", &merge_index, "with --merge: which merge event (1 = the first)");
  flags.Add("keyframes", &keyframe_dirs, "with --merge: dump folders, comma separated");
  flags.Add("out", &out, "output PNG (--keyframe, --pair) or folder (--merge)");
  const common::Status parsed = flags.Parse(argc, argv);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!parsed.ok()) return Fail(parsed.message() + "\n\n" + flags.Help());
  const int modes = !keyframe.empty() + !pair.empty() + !merge.empty();
  if (modes != 1) return Fail("give exactly one of --keyframe, --pair, --merge\n\n" + flags.Help());
  if (out.empty()) return Fail("--out is required");

  if (!keyframe.empty()) {
    auto kf = common::ReadKeyframeFile(keyframe);
    if (!kf.ok()) return Fail(kf.message());
    return Write(out, tools::KeyframePanels(*kf)) ? 0 : 1;
  }
  if (!pair.empty()) {
    const auto files = Split(pair);
    if (files.size() != 2) return Fail("--pair needs two files, comma separated");
    auto a = common::ReadKeyframeFile(files[0]);
    if (!a.ok()) return Fail(a.message());
    auto b = common::ReadKeyframeFile(files[1]);
    if (!b.ok()) return Fail(b.message());
    return Pair(*a, *b, out);
  }
  if (merge_index < 1) return Fail("--merge-index must be >= 1");
  auto pairs = tools::ReadMergePairs(merge, merge_index - 1);
  if (!pairs.ok()) return Fail(pairs.message());
  const auto dirs = Split(keyframe_dirs);
  if (dirs.empty()) return Fail("--merge needs --keyframes DIR1,DIR2 (the enodes' --dump-keyframes)");
  auto find = [&](common::KeyframeId id) -> std::string {
    for (const auto& d : dirs)
      if (fs::exists(fs::path(d) / common::KeyframeFileName(id)))
        return (fs::path(d) / common::KeyframeFileName(id)).string();
    return "";
  };
  for (const tools::MergePair& p : *pairs) {
    const std::string fa = find(p.a), fb = find(p.b);
    if (fa.empty() || fb.empty()) {
      std::cerr << "dslam-inspect: pair " << p.a.ToString() << " - " << p.b.ToString()
                << " not in the dump folders, trying the next\n";
      continue;
    }
    auto a = common::ReadKeyframeFile(fa);
    if (!a.ok()) return Fail(a.message());
    auto b = common::ReadKeyframeFile(fb);
    if (!b.ok()) return Fail(b.message());
    std::cout << "merge pair " << p.a.ToString() << " - " << p.b.ToString() << " (mnode: "
              << p.matches << " matches, " << p.inliers << " inliers)\n";
    if (!Write(out + "/keyframe_" + std::to_string(p.a.node) + "_" + std::to_string(p.a.local) + ".png",
               tools::KeyframePanels(*a)) ||
        !Write(out + "/keyframe_" + std::to_string(p.b.node) + "_" + std::to_string(p.b.local) + ".png",
               tools::KeyframePanels(*b)))
      return 1;
    return Pair(*a, *b, out + "/merge_pair.png");
  }
  return Fail("none of the merge's " + std::to_string(pairs->size()) +
              " keyframe pairs is in the dump folders " + keyframe_dirs);
}
