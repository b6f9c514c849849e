// Status and Result<T>: expected failures (I/O, config, decode) are returned, never thrown
// across threads or Asio handlers. [[nodiscard]] makes the caller look at them.
#pragma once

#include <optional>
#include <string>
#include <utility>

#include <glog/logging.h>

namespace dslam::common {

class [[nodiscard]] Status {
 public:
  Status() = default;
  static Status Ok() { return Status(); }
  static Status Error(std::string message) { return Status(std::move(message)); }

  bool ok() const { return !message_.has_value(); }
  explicit operator bool() const { return ok(); }
  const std::string& message() const {
    static const std::string kOk = "ok";
    return message_ ? *message_ : kOk;
  }
  // Prefixes the message with context, e.g. the file being read.
  Status WithContext(const std::string& context) const {
    return ok() ? *this : Status(context + ": " + *message_);
  }

 private:
  explicit Status(std::string message) : message_(std::move(message)) {}
  std::optional<std::string> message_;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    CHECK(!status_.ok()) << "Result built from an ok Status without a value";
  }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Status& status() const { return status_; }
  const std::string& message() const { return status_.message(); }

  const T& value() const& {
    CHECK(ok()) << "Result::value() on error: " << status_.message();
    return *value_;
  }
  T& value() & {
    CHECK(ok()) << "Result::value() on error: " << status_.message();
    return *value_;
  }
  T&& value() && {
    CHECK(ok()) << "Result::value() on error: " << status_.message();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace dslam::common

// Returns early from a function returning Status/Result when `expr` is an error.
#define DSLAM_RETURN_IF_ERROR(expr)                  \
  do {                                               \
    auto dslam_status_ = (expr);                     \
    if (!dslam_status_.ok()) return dslam_status_;   \
  } while (0)
