// Follows the mnode's events.jsonl as it grows and keeps its last lines (the web view's event
// log). Reads only what was appended since the last Poll; a line still being written (no
// newline yet) waits for the next one. One thread only (the web server's).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace dslam::mnode {

class EventTail {
 public:
  EventTail(std::string path, size_t keep) : path_(std::move(path)), keep_(keep) {}
  // Reads what was appended; returns whether any line arrived.
  bool Poll();
  std::vector<std::string> Lines() const { return {lines_.begin(), lines_.end()}; }

 private:
  std::string path_;
  size_t keep_;
  uint64_t offset_ = 0;
  std::string partial_;
  std::deque<std::string> lines_;
};

}  // namespace dslam::mnode
