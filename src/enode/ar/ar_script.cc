#include "enode/ar/ar_script.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace dslam::enode {

common::Result<std::vector<ArCommand>> ParseArScript(const std::string& text) {
  std::vector<ArCommand> out;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream s(line);
    std::string verb;
    if (!(s >> verb)) continue;
    const std::string where = "AR script line " + std::to_string(line_no) + ": ";
    ArCommand c;
    if (verb == "place") {
      if (!(s >> c.time_s >> c.u >> c.v)) return common::Status::Error(where + "place TIME U V [SIZE]");
      double size;
      if (s >> size) {
        if (!(size > 0)) return common::Status::Error(where + "SIZE must be positive");
        c.size_rel = size;
      }
    } else if (verb == "remove") {
      c.kind = ArCommand::Kind::kRemove;
      if (!(s >> c.time_s >> c.index) || c.index < 0)
        return common::Status::Error(where + "remove TIME N");
    } else {
      return common::Status::Error(where + "unknown command '" + verb + "'");
    }
    std::string extra;
    if (s >> extra) return common::Status::Error(where + "unexpected '" + extra + "'");
    if (!std::isfinite(c.time_s) || c.time_s < 0)
      return common::Status::Error(where + "bad time");
    out.push_back(c);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const ArCommand& a, const ArCommand& b) { return a.time_s < b.time_s; });
  return out;
}

common::Result<std::vector<ArCommand>> ReadArScript(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::Status::Error("cannot open AR script " + path);
  std::stringstream text;
  text << in.rdbuf();
  auto r = ParseArScript(text.str());
  if (!r.ok()) return r.status().WithContext(path);
  return r;
}

}  // namespace dslam::enode
