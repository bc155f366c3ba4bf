#pragma once
// Status and StatusOr<T>: how start-up code (config, devices, model files) reports failure with a
// readable reason. Loops do not use them: inside the loops faults travel as data.

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>

namespace autopilot::core {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // bad flag, bad config key or value
  kNotFound,         // missing file, device, channel
  kAlreadyExists,    // duplicate name in a table
  kFailedPrecondition,
  kUnavailable,  // a device or service that does not answer
  kInternal,
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return {}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "INVALID_ARGUMENT: config/sim.toml:3: unknown key 'telemetry.ur'".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgumentError(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status NotFoundError(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status AlreadyExistsError(std::string m) {
  return {StatusCode::kAlreadyExists, std::move(m)};
}
inline Status FailedPreconditionError(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status UnavailableError(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or the Status that explains why there is none.
template <class T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    if (status_.ok()) Die("StatusOr constructed from an OK status without a value");
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    Check();
    return *value_;
  }
  T& value() & {
    Check();
    return *value_;
  }
  T&& value() && {
    Check();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  void Check() const {
    if (!value_) Die(("StatusOr has no value: " + status_.ToString()).c_str());
  }
  [[noreturn]] static void Die(const char* what) {
    std::fprintf(stderr, "fatal: %s\n", what);
    std::abort();
  }

  Status status_;
  std::optional<T> value_;
};

}  // namespace autopilot::core

// Returns early from a function returning Status or StatusOr when `expr` is not OK.
#define AUTOPILOT_RETURN_IF_ERROR(expr)                  \
  do {                                                   \
    ::autopilot::core::Status status_or_error_ = (expr); \
    if (!status_or_error_.ok()) return status_or_error_; \
  } while (false)
