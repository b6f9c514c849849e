#include "mnode/status/status_screen.h"

#include <algorithm>
#include <vector>

namespace dslam::mnode {
namespace {

std::string Csi(int a, char op) { return "\x1b[" + std::to_string(a) + op; }
std::string MoveTo(int row) { return "\x1b[" + std::to_string(row) + ";1H"; }

}  // namespace

std::string StatusScreen::Draw(const std::string& text, int rows, int cols) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  // Keep at least a few rows for the log.
  const int fit = std::max(1, std::min<int>(static_cast<int>(lines.size()), rows - 3));
  lines.resize(fit);
  std::string out;
  const bool first = block_ == 0;
  if (first || rows != rows_ || cols != cols_ || fit > block_) {
    const int block = std::max(fit, first ? 0 : block_);
    if (first) {
      // Make room: scroll what is on screen up by the block's height, then go back up, so
      // the cursor (where the log goes on) stays above the block.
      out += std::string(block, '\n') + Csi(block, 'A');
      out +=
          "\x1b"
          "7";  // save the cursor
      out += "\x1b[1;" + std::to_string(rows - block) + "r";
      out +=
          "\x1b"
          "8";
    } else {
      // Resized (or the block grew): the old block may be anywhere now; clear the screen's
      // bottom part where the new block goes, and continue the log at the region's last row.
      out += "\x1b[1;" + std::to_string(rows - block) + "r";
      if (rows != rows_ || cols != cols_) out += "\x1b[2J";
      out += MoveTo(rows - block);
    }
    rows_ = rows;
    cols_ = cols;
    block_ = block;
  }
  out +=
      "\x1b"
      "7";
  const int top = rows_ - block_ + 1;
  for (int i = 0; i < block_; ++i) {
    out += MoveTo(top + i) + "\x1b[2K";
    if (i < fit) {
      std::string line = lines[i];
      if (cols_ > 1 && static_cast<int>(line.size()) > cols_ - 1) line.resize(cols_ - 1);
      out += line;
    }
  }
  out +=
      "\x1b"
      "8";
  return out;
}

std::string StatusScreen::Finish() const {
  if (block_ == 0) return "";
  return "\x1b[r" + MoveTo(rows_) + "\n";
}

}  // namespace dslam::mnode
