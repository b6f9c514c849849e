#include "mnode/http/event_tail.h"

#include <fstream>

namespace dslam::mnode {

bool EventTail::Poll() {
  std::ifstream in(path_, std::ios::binary);
  if (!in) return false;
  in.seekg(0, std::ios::end);
  const auto size = static_cast<uint64_t>(in.tellg());
  if (size < offset_) {  // replaced by a new file: start over
    offset_ = 0;
    partial_.clear();
  }
  if (size == offset_) return false;
  in.seekg(static_cast<std::streamoff>(offset_));
  std::string chunk(size - offset_, '\0');
  in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
  chunk.resize(static_cast<size_t>(in.gcount()));
  offset_ += chunk.size();
  partial_ += chunk;
  bool any = false;
  size_t start = 0;
  for (size_t end; (end = partial_.find('\n', start)) != std::string::npos; start = end + 1) {
    std::string line = partial_.substr(start, end - start);
    // Only whole objects are passed on: the web view embeds them in its JSON as they are.
    if (line.size() < 2 || line.front() != '{' || line.back() != '}') continue;
    lines_.push_back(std::move(line));
    if (lines_.size() > keep_) lines_.pop_front();
    any = true;
  }
  partial_.erase(0, start);
  return any;
}

}  // namespace dslam::mnode
