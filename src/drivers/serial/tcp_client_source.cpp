#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <string>
#include <utility>

#include "autopilot/drivers/net_source.hpp"
#include "fd_io.hpp"

namespace autopilot::drivers {

using internal::ErrnoText;

core::Status TcpClientOptions::Validate() const {
  const std::string where = "tcp " + host + ":" + std::to_string(port);
  if (host.empty()) return core::InvalidArgumentError("tcp: host is empty");
  if (port < 1 || port > 65535) {
    return core::InvalidArgumentError(where + ": port outside [1, 65535]");
  }
  if (!(connect_timeout_s > 0.0 && connect_timeout_s <= 60.0)) {
    return core::InvalidArgumentError(where + ": connect_timeout_s " +
                                      std::to_string(connect_timeout_s) + " outside (0, 60]");
  }
  if (!(reconnect_min_s > 0.0 && reconnect_min_s <= 60.0)) {
    return core::InvalidArgumentError(where + ": reconnect_min_s " +
                                      std::to_string(reconnect_min_s) + " outside (0, 60]");
  }
  if (!(reconnect_max_s >= reconnect_min_s && reconnect_max_s <= 600.0)) {
    return core::InvalidArgumentError(where + ": reconnect_max_s " +
                                      std::to_string(reconnect_max_s) +
                                      " outside [reconnect_min_s, 600]");
  }
  if (!(idle_timeout_s >= 0.0 && idle_timeout_s <= 3600.0)) {
    return core::InvalidArgumentError(where + ": idle_timeout_s " + std::to_string(idle_timeout_s) +
                                      " outside [0, 3600]");
  }
  return core::Status::Ok();
}

TcpClientSource::TcpClientSource(TcpClientOptions options, const core::Clock& clock)
    : options_(std::move(options)),
      clock_(clock),
      backoff_us_(core::FromSeconds(options_.reconnect_min_s)) {}

TcpClientSource::~TcpClientSource() { Close(); }

std::string TcpClientSource::Describe() const {
  const bool v6 = options_.host.find(':') != std::string::npos;
  return "tcp " + (v6 ? "[" + options_.host + "]" : options_.host) + ":" +
         std::to_string(options_.port);
}

core::Status TcpClientSource::Open() {
  if (core::Status valid = options_.Validate(); !valid.ok()) {
    SetLastError(valid.message());
    SetState(SourceState::kClosed);
    return valid;
  }
  if (fd_ >= 0) return core::Status::Ok();
  retrying_ = false;
  backoff_us_ = core::FromSeconds(options_.reconnect_min_s);
  SetState(SourceState::kReopening);
  core::Status started = StartConnect();
  if (!started.ok()) Fail(started.message());
  return started;
}

core::Status TcpClientSource::StartConnect() {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  if (const int gai = getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found); gai != 0) {
    return core::UnavailableError(Describe() + ": cannot resolve: " + gai_strerror(gai));
  }
  fd_ = socket(found->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    const int error = errno;
    freeaddrinfo(found);
    return core::UnavailableError(Describe() + ": socket: " + ErrnoText(error));
  }
  const int on = 1;
  setsockopt(fd_, SOL_SOCKET, SO_KEEPALIVE, &on, sizeof(on));
  const int r = connect(fd_, found->ai_addr, found->ai_addrlen);
  const int error = errno;
  freeaddrinfo(found);
  if (r != 0 && error != EINPROGRESS) {
    internal::CloseFd(fd_);
    return core::UnavailableError(Describe() + ": connect: " + ErrnoText(error));
  }
  connecting_ = true;
  connect_started_us_ = clock_.NowUs();
  return core::Status::Ok();
}

bool TcpClientSource::FinishConnect(core::TimeUs deadline_us) {
  const int revents = internal::WaitFd(fd_, POLLOUT, deadline_us);
  if (revents < 0) {
    Fail("connect: poll: " + ErrnoText(errno));
    return false;
  }
  if (revents == 0) {
    if (clock_.NowUs() - connect_started_us_ >= core::FromSeconds(options_.connect_timeout_s)) {
      Fail("connect: timed out");
    }
    return false;
  }
  int error = 0;
  socklen_t len = sizeof(error);
  if (getsockopt(fd_, SOL_SOCKET, SO_ERROR, &error, &len) != 0) error = errno;
  if (error != 0) {
    Fail("connect: " + ErrnoText(error));
    return false;
  }
  connecting_ = false;
  SetState(SourceState::kOpen);
  if (retrying_) CountReopen();
  backoff_us_ = core::FromSeconds(options_.reconnect_min_s);
  last_rx_us_ = clock_.NowUs();
  return true;
}

void TcpClientSource::Fail(const std::string& what) {
  CountOpenFailure();
  internal::CloseFd(fd_);
  connecting_ = false;
  retrying_ = true;
  SetLastError(Describe() + ": " + what);
  SetState(SourceState::kReopening);
  next_attempt_us_ = clock_.NowUs() + backoff_us_;
  backoff_us_ = std::min(2 * backoff_us_, core::FromSeconds(options_.reconnect_max_s));
}

void TcpClientSource::Lose(IoStatus why, const std::string& what) {
  if (why == IoStatus::kError) {
    CountError();
  } else {
    CountDisconnect();
  }
  internal::CloseFd(fd_);
  connecting_ = false;
  retrying_ = true;
  SetLastError(Describe() + ": " + what);
  SetState(SourceState::kReopening);
  next_attempt_us_ = clock_.NowUs() + backoff_us_;
  backoff_us_ = std::min(2 * backoff_us_, core::FromSeconds(options_.reconnect_max_s));
}

IoResult TcpClientSource::ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) {
  if (buf.empty()) return {0, IoStatus::kTimeout};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  if (fd_ < 0) {
    if (state() != SourceState::kReopening) return {0, IoStatus::kClosed};
    if (!internal::ReopenDue(clock_, next_attempt_us_, deadline_us)) return {0, IoStatus::kClosed};
    if (core::Status started = StartConnect(); !started.ok()) {
      Fail(started.message());
      return {0, IoStatus::kClosed};
    }
  }
  if (connecting_ && !FinishConnect(deadline_us)) return {0, IoStatus::kClosed};

  const core::DurationUs idle_us = core::FromSeconds(options_.idle_timeout_s);
  if (idle_us > 0 && clock_.NowUs() - last_rx_us_ > idle_us) {
    Lose(IoStatus::kClosed,
         "silent for more than " + std::to_string(options_.idle_timeout_s) + " s");
    return {0, IoStatus::kClosed};
  }
  const int revents = internal::WaitFd(fd_, POLLIN, deadline_us);
  if (revents < 0) {
    Lose(IoStatus::kError, "poll: " + ErrnoText(errno));
    return {0, IoStatus::kError};
  }
  if (revents == 0) return {0, IoStatus::kTimeout};
  const ssize_t n = recv(fd_, buf.data(), buf.size(), 0);
  if (n > 0) {
    CountIn(static_cast<std::size_t>(n));
    last_rx_us_ = clock_.NowUs();
    return {static_cast<std::size_t>(n), IoStatus::kData};
  }
  if (n == 0) {
    Lose(IoStatus::kClosed, "peer closed the connection");
    return {0, IoStatus::kClosed};
  }
  const int error = errno;
  if (error == EAGAIN || error == EWOULDBLOCK || error == EINTR) return {0, IoStatus::kTimeout};
  if (internal::IsGoneError(error)) {
    Lose(IoStatus::kClosed, "connection lost (" + ErrnoText(error) + ")");
    return {0, IoStatus::kClosed};
  }
  Lose(IoStatus::kError, "recv: " + ErrnoText(error));
  return {0, IoStatus::kError};
}

IoResult TcpClientSource::Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) {
  if (fd_ < 0 || connecting_) return {0, IoStatus::kClosed};
  if (data.empty()) return {0, IoStatus::kData};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  const internal::WriteOutcome out = internal::WriteUntil(fd_, data, deadline_us, true);
  CountOut(out.bytes);
  const internal::WriteVerdict v = internal::JudgeWrite(out, "send");
  if (v.lose_with != IoStatus::kData) Lose(v.lose_with, v.error);
  return v.result;
}

void TcpClientSource::Close() {
  internal::CloseFd(fd_);
  connecting_ = false;
  SetState(SourceState::kClosed);
}

}  // namespace autopilot::drivers
