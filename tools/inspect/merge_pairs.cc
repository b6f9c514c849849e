#include "inspect/merge_pairs.h"

#include <algorithm>
#include <fstream>

namespace dslam::tools {
namespace {

// The string value of "key": "..." in `object`.
std::string StringField(const std::string& object, const std::string& key) {
  const auto k = object.find("\"" + key + "\"");
  if (k == std::string::npos) return "";
  const auto open = object.find('"', object.find(':', k) + 1);
  const auto close = object.find('"', open + 1);
  if (open == std::string::npos || close == std::string::npos) return "";
  return object.substr(open + 1, close - open - 1);
}

int IntField(const std::string& object, const std::string& key) {
  const auto k = object.find("\"" + key + "\"");
  if (k == std::string::npos) return 0;
  return std::atoi(object.c_str() + object.find(':', k) + 1);
}

}  // namespace

common::Result<common::KeyframeId> ParseKeyframeId(const std::string& text) {
  const auto colon = text.find(':');
  char* end = nullptr;
  if (colon == std::string::npos) return common::Status::Error("bad keyframe id '" + text + "'");
  unsigned long node = std::strtoul(text.c_str(), &end, 10);
  if (*end == '.') {  // a sub-map: "node.k:local"
    const unsigned long k = std::strtoul(end + 1, &end, 10);
    node = common::SubmapId(static_cast<uint32_t>(node), static_cast<uint32_t>(k));
  }
  if (end != text.c_str() + colon) return common::Status::Error("bad keyframe id '" + text + "'");
  const unsigned long local = std::strtoul(text.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || colon + 1 == text.size())
    return common::Status::Error("bad keyframe id '" + text + "'");
  return common::KeyframeId{static_cast<uint32_t>(node), static_cast<uint32_t>(local)};
}

common::Result<std::vector<MergePair>> ReadMergePairs(const std::string& path, int index) {
  std::ifstream in(path);
  if (!in) return common::Status::Error("cannot open event log " + path);
  std::string line;
  int seen = 0;
  while (std::getline(in, line)) {
    if (line.find("\"event\": \"merge\"") == std::string::npos) continue;
    if (seen++ < index) continue;
    const auto key = line.find("\"pairs\"");
    if (key == std::string::npos)
      return common::Status::Error(path + ": the merge event lists no keyframe pairs (an mnode "
                                          "older than the \"pairs\" field)");
    std::vector<MergePair> pairs;
    size_t pos = line.find('[', key);
    const size_t end = line.find(']', pos);
    while (pos != std::string::npos && pos < end) {
      const auto open = line.find('{', pos);
      if (open == std::string::npos || open > end) break;
      const auto close = line.find('}', open);
      const std::string object = line.substr(open, close - open + 1);
      auto a = ParseKeyframeId(StringField(object, "a"));
      auto b = ParseKeyframeId(StringField(object, "b"));
      if (!a.ok() || !b.ok()) return common::Status::Error(path + ": unreadable merge pair " + object);
      pairs.push_back({*a, *b, IntField(object, "matches"), IntField(object, "inliers")});
      pos = close + 1;
    }
    std::stable_sort(pairs.begin(), pairs.end(),
                     [](const MergePair& x, const MergePair& y) { return x.inliers > y.inliers; });
    return pairs;
  }
  return common::Status::Error(path + ": no merge event #" + std::to_string(index + 1));
}

}  // namespace dslam::tools
