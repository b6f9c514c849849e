// The mnode's terminal status as one block at the bottom of the terminal, redrawn in place,
// with the log scrolling above it: the block's rows are kept out of the terminal's scroll
// region (DECSTBM), so log lines written to the same terminal (stderr) scroll only the rows
// above it and never land between two drawings. Pure: turns a status text and the
// terminal's size into the bytes to write; the caller writes them in one write().
#pragma once

#include <string>

namespace dslam::mnode {

class StatusScreen {
 public:
  // `rows` x `cols` is the terminal's current size (TIOCGWINSZ); a change of size, or a block
  // that grew, sets the region again. Lines longer than the terminal are cut, not wrapped.
  std::string Draw(const std::string& text, int rows, int cols);
  // Gives the whole terminal back to scrolling and leaves the last block on screen, with the
  // cursor below it.
  std::string Finish() const;
  int block_rows() const { return block_; }

 private:
  int rows_ = 0, cols_ = 0;
  int block_ = 0;  // rows kept for the status at the bottom
};

}  // namespace dslam::mnode
