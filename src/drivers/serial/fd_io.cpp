#include "fd_io.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <ctime>
#include <system_error>

namespace autopilot::drivers::internal {

std::string ErrnoText(int error) { return std::generic_category().message(error); }

core::TimeUs RealNowUs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<core::TimeUs>(ts.tv_sec) * core::kUsPerSecond + ts.tv_nsec / 1000;
}

namespace {
timespec ToTimespec(core::DurationUs us) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(us / core::kUsPerSecond);
  ts.tv_nsec = static_cast<long>((us % core::kUsPerSecond) * 1000);
  return ts;
}
}  // namespace

void SleepUs(core::DurationUs us) {
  if (us <= 0) return;
  timespec ts = ToTimespec(us);
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

int WaitFd(int fd, short events, core::TimeUs deadline_us) {
  while (true) {
    const core::DurationUs left_us = deadline_us - RealNowUs();
    pollfd pfd{fd, events, 0};
    const timespec ts = ToTimespec(left_us > 0 ? left_us : 0);
    const int r = ppoll(&pfd, 1, &ts, nullptr);
    if (r > 0) return pfd.revents;
    if (r == 0) return 0;
    if (errno != EINTR) return -1;
  }
}

bool IsGoneError(int error) {
  switch (error) {
    case EIO:
    case ENODEV:
    case ENXIO:
    case EPIPE:
    case ECONNRESET:
    case ECONNABORTED:
    case ENOTCONN:
    case ETIMEDOUT:
    case EHOSTUNREACH:
    case ENETUNREACH:
    case ENETDOWN:
      return true;
    default:
      return false;
  }
}

void CloseFd(int& fd) {
  if (fd < 0) return;
  close(fd);  // EINTR on close still releases the descriptor on Linux: never retry
  fd = -1;
}

bool MakeNonBlocking(int fd) {
  const int flags = fcntl(fd, F_GETFL);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) != 0) return false;
  const int fd_flags = fcntl(fd, F_GETFD);
  return fd_flags >= 0 && fcntl(fd, F_SETFD, fd_flags | FD_CLOEXEC) == 0;
}

WriteOutcome WriteUntil(int fd, std::span<const std::uint8_t> data, core::TimeUs deadline_us,
                        bool is_socket) {
  WriteOutcome out;
  while (out.bytes < data.size()) {
    const std::uint8_t* p = data.data() + out.bytes;
    const std::size_t left = data.size() - out.bytes;
    const ssize_t n = is_socket ? send(fd, p, left, MSG_NOSIGNAL) : write(fd, p, left);
    if (n > 0) {
      out.bytes += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      out.error = errno;
      return out;
    }
    const int revents = WaitFd(fd, POLLOUT, deadline_us);
    if (revents < 0) {
      out.error = errno;
      return out;
    }
    if (revents == 0) {
      out.timed_out = true;
      return out;
    }
    if ((revents & POLLOUT) == 0) {  // POLLERR/POLLHUP without room: the next write says why
      const ssize_t probe = is_socket ? send(fd, p, left, MSG_NOSIGNAL) : write(fd, p, left);
      if (probe > 0) {
        out.bytes += static_cast<std::size_t>(probe);
        continue;
      }
      out.error = probe < 0 ? errno : EIO;
      return out;
    }
  }
  return out;
}

bool ReopenDue(const core::Clock& clock, core::TimeUs next_attempt_us, core::TimeUs deadline_us) {
  const core::DurationUs wait_us = next_attempt_us - clock.NowUs();
  if (wait_us <= 0) return true;
  SleepUs(std::min(wait_us, deadline_us - RealNowUs()));
  return clock.NowUs() >= next_attempt_us;
}

WriteVerdict JudgeWrite(const WriteOutcome& out, const char* what) {
  WriteVerdict v;
  if (out.error != 0) {
    const IoStatus s = IsGoneError(out.error) ? IoStatus::kClosed : IoStatus::kError;
    v.result = {out.bytes, s};
    v.lose_with = s;
    v.error = std::string(what) + ": " + ErrnoText(out.error);
    return v;
  }
  v.result = {out.bytes, out.timed_out ? IoStatus::kTimeout : IoStatus::kData};
  return v;
}

}  // namespace autopilot::drivers::internal
