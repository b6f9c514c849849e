// The mnode's event log (--out DIR/events.jsonl): one JSON object per line for every
// decision (loop closures, merges, nodes joining/leaving), flushed as written so a crash
// loses nothing already decided.
#pragma once

#include <fstream>
#include <mutex>
#include <string>

#include "common/core/json.h"
#include "common/core/status.h"
#include "common/geometry/sim3.h"

namespace dslam::mnode {

// Builds one JSON object; keys in insertion order.
class JsonObject {
 public:
  JsonObject& Add(const std::string& key, const std::string& value);
  JsonObject& Add(const std::string& key, const char* value) { return Add(key, std::string(value)); }
  JsonObject& Add(const std::string& key, double value);
  JsonObject& Add(const std::string& key, int64_t value);
  JsonObject& Add(const std::string& key, int value) { return Add(key, static_cast<int64_t>(value)); }
  JsonObject& Add(const std::string& key, uint32_t value) { return Add(key, static_cast<int64_t>(value)); }
  JsonObject& Add(const std::string& key, const common::Sim3d& value);
  JsonObject& AddRaw(const std::string& key, const std::string& json);
  std::string str() const { return "{" + body_ + "}"; }

 private:
  void Key(const std::string& key);
  std::string body_;
};

using common::JsonEscape;

class EventLog {
 public:
  EventLog() = default;  // disabled: Write does nothing
  common::Status Open(const std::string& path);
  bool enabled() const { return out_.is_open(); }
  // Adds "t" (seconds since the log was opened) and "event".
  void Write(const std::string& event, JsonObject fields);

 private:
  std::mutex mutex_;
  std::ofstream out_;  // guarded by mutex_
  double start_s_ = 0;
};

}  // namespace dslam::mnode
