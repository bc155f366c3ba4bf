#include "autopilot/drivers/pty.hpp"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>  // posix_openpt, grantpt, unlockpt, ptsname_r
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <string>
#include <utility>

#include "fd_io.hpp"
#include "tty_config.hpp"

namespace autopilot::drivers {

using internal::ErrnoText;

namespace {
int MakeRaw(int fd) {
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) return errno;
  cfmakeraw(&tio);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  return tcsetattr(fd, TCSANOW, &tio) == 0 ? 0 : errno;
}
}  // namespace

core::StatusOr<PtyPair> PtyPair::Create() {
  PtyPair pair;
  pair.master_fd_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (pair.master_fd_ < 0) return core::UnavailableError("pty: posix_openpt: " + ErrnoText(errno));
  std::array<char, 128> name{};
  if (grantpt(pair.master_fd_) != 0 || unlockpt(pair.master_fd_) != 0 ||
      ptsname_r(pair.master_fd_, name.data(), name.size()) != 0) {
    return core::UnavailableError("pty: grantpt/unlockpt/ptsname: " + ErrnoText(errno));
  }
  pair.slave_path_ = name.data();
  // Holding one slave descriptor keeps the master readable (no EIO) while a driver reopens.
  pair.slave_fd_ = open(name.data(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (pair.slave_fd_ < 0) {
    return core::UnavailableError("pty: open " + pair.slave_path_ + ": " + ErrnoText(errno));
  }
  if (int error = MakeRaw(pair.slave_fd_); error != 0) {
    return core::UnavailableError("pty: raw mode on " + pair.slave_path_ + ": " + ErrnoText(error));
  }
  if (int error = MakeRaw(pair.master_fd_); error != 0) {
    return core::UnavailableError("pty: raw mode on the master: " + ErrnoText(error));
  }
  if (!internal::MakeNonBlocking(pair.master_fd_)) {
    return core::UnavailableError("pty: non-blocking master: " + ErrnoText(errno));
  }
  return pair;
}

PtyPair::~PtyPair() { Close(); }

int PtyPair::SlaveBaud() const {
  int baud = 0;
  return slave_fd_ >= 0 && internal::ReadTtyBaud(slave_fd_, &baud) == 0 ? baud : 0;
}

PtyPair::PtyPair(PtyPair&& other) noexcept
    : master_fd_(std::exchange(other.master_fd_, -1)),
      slave_fd_(std::exchange(other.slave_fd_, -1)),
      slave_path_(std::move(other.slave_path_)) {}

PtyPair& PtyPair::operator=(PtyPair&& other) noexcept {
  if (this != &other) {
    Close();
    master_fd_ = std::exchange(other.master_fd_, -1);
    slave_fd_ = std::exchange(other.slave_fd_, -1);
    slave_path_ = std::move(other.slave_path_);
  }
  return *this;
}

void PtyPair::Close() {
  internal::CloseFd(slave_fd_);
  internal::CloseFd(master_fd_);
}

IoResult PtyPair::WriteMaster(std::span<const std::uint8_t> data, core::DurationUs timeout_us) {
  if (master_fd_ < 0) return {0, IoStatus::kClosed};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  const internal::WriteOutcome out = internal::WriteUntil(master_fd_, data, deadline_us, false);
  if (out.error != 0) return {out.bytes, IoStatus::kError};
  return {out.bytes, out.timed_out ? IoStatus::kTimeout : IoStatus::kData};
}

IoResult PtyPair::ReadMaster(std::span<std::uint8_t> buf, core::DurationUs timeout_us) {
  if (master_fd_ < 0) return {0, IoStatus::kClosed};
  if (buf.empty()) return {0, IoStatus::kTimeout};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  const int revents = internal::WaitFd(master_fd_, POLLIN, deadline_us);
  if (revents < 0) return {0, IoStatus::kError};
  if (revents == 0) return {0, IoStatus::kTimeout};
  const ssize_t n = read(master_fd_, buf.data(), buf.size());
  if (n > 0) return {static_cast<std::size_t>(n), IoStatus::kData};
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return {0, IoStatus::kTimeout};
  return {0, IoStatus::kError};
}

core::Status PacedWriterOptions::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(pacing.Validate());
  if (max_queue_bytes < 1) return core::InvalidArgumentError("paced writer: max_queue_bytes is 0");
  if (min_write_interval_us < 0 || min_write_interval_us > 100'000) {
    return core::InvalidArgumentError("paced writer: min_write_interval_us " +
                                      std::to_string(min_write_interval_us) +
                                      " outside [0, 100000]");
  }
  return core::Status::Ok();
}

PacedWriter::PacedWriter(int fd, const PacedWriterOptions& options)
    : fd_(fd),
      max_queue_bytes_(options.max_queue_bytes),
      min_write_interval_us_(options.min_write_interval_us),
      pacer_(options.pacing) {}

std::size_t PacedWriter::Enqueue(std::span<const std::uint8_t> data, core::TimeUs now_us) {
  const std::size_t room = max_queue_bytes_ > queue_.size() ? max_queue_bytes_ - queue_.size() : 0;
  const std::size_t accepted = std::min(room, data.size());
  counters_.bytes_dropped += data.size() - accepted;
  queue_.insert(queue_.end(), data.begin(), data.begin() + static_cast<std::ptrdiff_t>(accepted));
  pacer_.Enqueue(accepted, now_us);
  return accepted;
}

IoResult PacedWriter::Pump(core::TimeUs now_us) {
  std::size_t due = pacer_.Due(now_us);
  std::size_t written = 0;
  std::array<std::uint8_t, 4096> chunk{};
  while (due > 0) {
    const std::size_t n = std::min(due, chunk.size());
    std::copy_n(queue_.begin(), n, chunk.begin());
    const ssize_t w = write(fd_, chunk.data(), n);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;  // the reader is behind: keep queued
      ++counters_.write_errors;
      return {written, IoStatus::kError};
    }
    const auto done = static_cast<std::size_t>(w);
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(done));
    pacer_.MarkSent(done, now_us);
    counters_.bytes_written += done;
    written += done;
    due -= done;
    if (done < n) break;
  }
  return {written, written > 0 ? IoStatus::kData : IoStatus::kTimeout};
}

IoResult PacedWriter::WriteRealTime(std::span<const std::uint8_t> data, const core::Clock& clock,
                                    core::DurationUs timeout_us) {
  if (clock.IsVirtual()) return {0, IoStatus::kError};
  const core::TimeUs start_us = clock.NowUs();
  const core::TimeUs deadline_us = start_us + std::max<core::DurationUs>(timeout_us, 0);
  const bool dropped = Enqueue(data, start_us) < data.size();
  std::size_t written = 0;
  while (!queue_.empty()) {
    const core::TimeUs now_us = clock.NowUs();
    const IoResult pumped = Pump(now_us);
    written += pumped.bytes;
    if (pumped.status == IoStatus::kError) return {written, IoStatus::kError};
    if (queue_.empty()) break;
    if (now_us >= deadline_us) return {written, IoStatus::kTimeout};
    const core::TimeUs next_us =
        std::min(std::max(pacer_.NextDueUs(now_us), now_us + min_write_interval_us_), deadline_us);
    if (next_us > now_us) {
      internal::SleepUs(next_us - now_us);
    } else if (internal::WaitFd(fd_, POLLOUT, internal::RealNowUs() + 1000) < 0) {
      ++counters_.write_errors;  // due but the fd is full: wait for room, at most 1 ms a turn
      return {written, IoStatus::kError};
    }
  }
  return {written, dropped ? IoStatus::kError : IoStatus::kData};
}

}  // namespace autopilot::drivers
