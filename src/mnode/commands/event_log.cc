#include "mnode/commands/event_log.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace dslam::mnode {
namespace {
double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void JsonObject::Key(const std::string& key) {
  if (!body_.empty()) body_ += ", ";
  body_ += "\"" + JsonEscape(key) + "\": ";
}

JsonObject& JsonObject::Add(const std::string& key, const std::string& value) {
  Key(key);
  body_ += "\"" + JsonEscape(value) + "\"";
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, double value) {
  Key(key);
  if (!std::isfinite(value)) {
    body_ += "null";
  } else {
    std::ostringstream s;
    s.precision(10);
    s << value;
    body_ += s.str();
  }
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, int64_t value) {
  Key(key);
  body_ += std::to_string(value);
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, const common::Sim3d& v) {
  JsonObject o;
  std::ostringstream t, q;
  t.precision(12);
  q.precision(12);
  t << "[" << v.translation.x() << ", " << v.translation.y() << ", " << v.translation.z() << "]";
  q << "[" << v.rotation.x() << ", " << v.rotation.y() << ", " << v.rotation.z() << ", "
    << v.rotation.w() << "]";
  o.AddRaw("t", t.str());
  o.AddRaw("q_xyzw", q.str());
  o.Add("s", v.scale);
  return AddRaw(key, o.str());
}

JsonObject& JsonObject::AddRaw(const std::string& key, const std::string& json) {
  Key(key);
  body_ += json;
  return *this;
}

common::Status EventLog::Open(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  out_.open(path, std::ios::app);
  if (!out_) return common::Status::Error("cannot open event log " + path);
  start_s_ = NowS();
  return common::Status::Ok();
}

void EventLog::Write(const std::string& event, JsonObject fields) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!out_.is_open()) return;
  JsonObject line;
  line.Add("t", NowS() - start_s_).Add("event", event);
  std::string body = line.str();
  const std::string rest = fields.str();
  if (rest.size() > 2) body = body.substr(0, body.size() - 1) + ", " + rest.substr(1);
  out_ << body << "\n";
  out_.flush();
}

}  // namespace dslam::mnode
