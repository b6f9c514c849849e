// Reading what a run wrote, for tests: a whole file, lines of a log that mention a word, and
// an integer or number field of a JSON file such as stats.json.
#pragma once

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

namespace dslam::testing {

// The whole of `path` ("" when it cannot be read).
inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Lines of `path` containing `word` (0 when the file cannot be read).
inline int CountLines(const std::string& path, const std::string& word) {
  std::ifstream in(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) n += line.find(word) != std::string::npos;
  return n;
}

// The integer after `"key": ` in `file`; -1 when absent.
inline int JsonInt(const std::string& file, const std::string& key) {
  std::smatch m;
  const std::string text = ReadText(file);
  if (!std::regex_search(text, m, std::regex("\"" + key + "\": (-?[0-9]+)"))) return -1;
  return std::stoi(m[1]);
}

// The number after `"key": ` in `file`; NaN when absent.
inline double JsonNumber(const std::string& file, const std::string& key) {
  std::smatch m;
  const std::string text = ReadText(file);
  if (!std::regex_search(text, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)")))
    return std::nan("");
  return std::stod(m[1]);
}

}  // namespace dslam::testing
