#include "autopilot/drivers/byte_source.hpp"

#include <utility>

#include "fd_io.hpp"

namespace autopilot::drivers {

const char* IoStatusName(IoStatus status) {
  switch (status) {
    case IoStatus::kData:
      return "data";
    case IoStatus::kTimeout:
      return "timeout";
    case IoStatus::kClosed:
      return "closed";
    case IoStatus::kError:
      return "error";
  }
  return "unknown";
}

const char* SourceStateName(SourceState state) {
  switch (state) {
    case SourceState::kClosed:
      return "closed";
    case SourceState::kOpen:
      return "open";
    case SourceState::kReopening:
      return "reopening";
  }
  return "unknown";
}

std::string ByteSource::last_error() const {
  std::lock_guard<std::mutex> lock(error_mutex_);
  return last_error_;
}

void ByteSource::SetLastError(std::string error) {
  std::lock_guard<std::mutex> lock(error_mutex_);
  last_error_ = std::move(error);
}

ByteSourceCounters ByteSource::counters() const {
  ByteSourceCounters c;
  c.bytes_in = bytes_in_.load(std::memory_order_relaxed);
  c.bytes_out = bytes_out_.load(std::memory_order_relaxed);
  c.reopens = reopens_.load(std::memory_order_relaxed);
  c.disconnects = disconnects_.load(std::memory_order_relaxed);
  c.errors = errors_.load(std::memory_order_relaxed);
  c.open_failures = open_failures_.load(std::memory_order_relaxed);
  return c;
}

bool ByteSource::ReopenWhenDue(const core::Clock& clock, core::TimeUs deadline_us,
                               core::TimeUs* next_attempt_us, core::DurationUs retry_us,
                               const std::function<core::Status()>& open) {
  if (state() != SourceState::kReopening) return false;
  if (!internal::ReopenDue(clock, *next_attempt_us, deadline_us)) return false;
  if (const core::Status opened = open(); !opened.ok()) {
    CountOpenFailure();
    SetLastError(opened.message());
    *next_attempt_us = clock.NowUs() + retry_us;
    return false;
  }
  CountReopen();
  return true;
}

}  // namespace autopilot::drivers
