#include "autopilot/drivers/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <string>
#include <utility>

#include "fd_io.hpp"
#include "tty_config.hpp"

namespace autopilot::drivers {

using internal::ErrnoText;

core::Status SerialPortOptions::Validate() const {
  if (path.empty()) return core::InvalidArgumentError("serial: path is empty");
  if (baud < 50 || baud > 12'000'000) {
    return core::InvalidArgumentError("serial " + path + ": baud " + std::to_string(baud) +
                                      " outside [50, 12000000]");
  }
  if (!(reopen_period_s >= 0.001 && reopen_period_s <= 60.0)) {
    return core::InvalidArgumentError("serial " + path + ": reopen_period_s " +
                                      std::to_string(reopen_period_s) + " outside [0.001, 60]");
  }
  return core::Status::Ok();
}

SerialPort::SerialPort(SerialPortOptions options, const core::Clock& clock)
    : options_(std::move(options)), clock_(clock) {}

SerialPort::~SerialPort() { Close(); }

std::string SerialPort::Describe() const {
  return "serial " + options_.path + " " + std::to_string(options_.baud) + " baud";
}

core::Status SerialPort::Open() {
  if (core::Status valid = options_.Validate(); !valid.ok()) {
    SetLastError(valid.message());
    SetState(SourceState::kClosed);
    return valid;
  }
  if (fd_ >= 0) return core::Status::Ok();
  core::Status opened = TryOpen();
  if (!opened.ok()) {
    CountOpenFailure();
    SetLastError(opened.message());
    SetState(SourceState::kReopening);
    next_attempt_us_ = clock_.NowUs() + core::FromSeconds(options_.reopen_period_s);
  }
  return opened;
}

core::Status SerialPort::TryOpen() {
  int fd = open(options_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    return {error == ENOENT ? core::StatusCode::kNotFound : core::StatusCode::kUnavailable,
            Describe() + ": open: " + ErrnoText(error)};
  }
  int achieved_baud = 0;
  if (const int error = internal::ConfigureRawTty(fd, options_.baud, &achieved_baud); error != 0) {
    internal::CloseFd(fd);
    return core::UnavailableError(Describe() + ": cannot set raw 8N1 (" +
                                  (error == ENOTTY ? std::string("not a tty") : ErrnoText(error)) +
                                  ")");
  }
  // A UART receiver tolerates a few percent of rate error; more than that is garbage on the wire.
  if (achieved_baud > 0 && std::abs(achieved_baud - options_.baud) * 100 > options_.baud * 3) {
    internal::CloseFd(fd);
    return core::UnavailableError(Describe() + ": the driver can only do " +
                                  std::to_string(achieved_baud) + " baud");
  }
  if (options_.exclusive && internal::SetExclusive(fd, true) != 0) CountError();
  // Bytes queued before the open belong to a previous session (or a half-sent packet).
  if (options_.flush_on_open && internal::FlushTty(fd, 2) != 0) CountError();
  fd_ = fd;
  SetState(SourceState::kOpen);
  int dtr = dtr_wanted_;
  if (dtr < 0 && options_.dtr != DtrAtOpen::kUnchanged) dtr = options_.dtr == DtrAtOpen::kAssert;
  if (dtr >= 0) {
    // The port is usable without DTR (a pty has none): report, do not fail the open.
    if (core::Status applied = ApplyDtr(dtr == 1); !applied.ok()) SetLastError(applied.message());
  }
  return core::Status::Ok();
}

void SerialPort::Lose(IoStatus why, const std::string& what) {
  if (why == IoStatus::kError) {
    CountError();
  } else {
    CountDisconnect();
  }
  if (fd_ >= 0 && options_.exclusive) internal::SetExclusive(fd_, false);
  internal::CloseFd(fd_);
  SetLastError(Describe() + ": " + what);
  SetState(SourceState::kReopening);
  next_attempt_us_ = clock_.NowUs() + core::FromSeconds(options_.reopen_period_s);
}

IoResult SerialPort::ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) {
  if (buf.empty()) return {0, IoStatus::kTimeout};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  if (fd_ < 0 &&
      !ReopenWhenDue(clock_, deadline_us, &next_attempt_us_,
                     core::FromSeconds(options_.reopen_period_s), [this] { return TryOpen(); })) {
    return {0, IoStatus::kClosed};
  }
  const int revents = internal::WaitFd(fd_, POLLIN, deadline_us);
  if (revents < 0) {
    Lose(IoStatus::kError, "poll: " + ErrnoText(errno));
    return {0, IoStatus::kError};
  }
  if (revents == 0) return {0, IoStatus::kTimeout};
  if ((revents & POLLNVAL) != 0) {
    Lose(IoStatus::kError, "poll: invalid descriptor");
    return {0, IoStatus::kError};
  }
  // Read even on POLLHUP: bytes that arrived before the device vanished are still queued.
  const ssize_t n = read(fd_, buf.data(), buf.size());
  if (n > 0) {
    CountIn(static_cast<std::size_t>(n));
    return {static_cast<std::size_t>(n), IoStatus::kData};
  }
  if (n == 0) {
    Lose(IoStatus::kClosed, "hung up");
    return {0, IoStatus::kClosed};
  }
  const int error = errno;
  if (error == EAGAIN || error == EINTR) {
    if ((revents & (POLLHUP | POLLERR)) == 0) return {0, IoStatus::kTimeout};
    Lose(IoStatus::kClosed, "hung up");
    return {0, IoStatus::kClosed};
  }
  if (internal::IsGoneError(error)) {
    Lose(IoStatus::kClosed, "device gone (read: " + ErrnoText(error) + ")");
    return {0, IoStatus::kClosed};
  }
  Lose(IoStatus::kError, "read: " + ErrnoText(error));
  return {0, IoStatus::kError};
}

IoResult SerialPort::Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) {
  if (fd_ < 0) return {0, IoStatus::kClosed};
  if (data.empty()) return {0, IoStatus::kData};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  const internal::WriteOutcome out = internal::WriteUntil(fd_, data, deadline_us, false);
  CountOut(out.bytes);
  const internal::WriteVerdict v = internal::JudgeWrite(out, "write");
  if (v.lose_with != IoStatus::kData) Lose(v.lose_with, v.error);
  return v.result;
}

void SerialPort::Close() {
  if (fd_ >= 0 && options_.exclusive) internal::SetExclusive(fd_, false);
  internal::CloseFd(fd_);
  SetState(SourceState::kClosed);
}

core::Status SerialPort::ApplyDtr(bool asserted) {
  const int error = internal::SetDtrLine(fd_, asserted);
  if (error == 0) return core::Status::Ok();
  if (error == ENOTTY || error == EINVAL) {
    return core::FailedPreconditionError(Describe() + ": no DTR line on this device (" +
                                         ErrnoText(error) + ")");
  }
  CountError();
  return core::UnavailableError(Describe() + ": DTR: " + ErrnoText(error));
}

core::Status SerialPort::SetDtr(bool asserted) {
  dtr_wanted_ = asserted ? 1 : 0;
  if (fd_ < 0) {
    return core::FailedPreconditionError(Describe() +
                                         ": not open; DTR is applied at the next open");
  }
  return ApplyDtr(asserted);
}

core::Status SerialPort::Flush(FlushQueue queue) {
  if (fd_ < 0) return core::FailedPreconditionError(Describe() + ": not open");
  const int which = queue == FlushQueue::kInput ? 0 : (queue == FlushQueue::kOutput ? 1 : 2);
  if (const int error = internal::FlushTty(fd_, which); error != 0) {
    CountError();
    return core::UnavailableError(Describe() + ": flush: " + ErrnoText(error));
  }
  return core::Status::Ok();
}

}  // namespace autopilot::drivers
