#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "autopilot/drivers/net_source.hpp"
#include "fd_io.hpp"

namespace autopilot::drivers {

using internal::ErrnoText;

core::Status UdpSourceOptions::Validate() const {
  const std::string where = "udp " + bind_address + ":" + std::to_string(port);
  if (bind_address.empty()) return core::InvalidArgumentError("udp: bind_address is empty");
  if (port < 0 || port > 65535) {
    return core::InvalidArgumentError(where + ": port outside [0, 65535]");
  }
  if (max_datagram_bytes < 64 || max_datagram_bytes > 65507) {
    return core::InvalidArgumentError(where + ": max_datagram_bytes " +
                                      std::to_string(max_datagram_bytes) + " outside [64, 65507]");
  }
  if (!(reopen_period_s >= 0.001 && reopen_period_s <= 60.0)) {
    return core::InvalidArgumentError(where + ": reopen_period_s " +
                                      std::to_string(reopen_period_s) + " outside [0.001, 60]");
  }
  return core::Status::Ok();
}

UdpSource::UdpSource(UdpSourceOptions options, const core::Clock& clock)
    : options_(std::move(options)), clock_(clock) {}

UdpSource::~UdpSource() { Close(); }

std::string UdpSource::Describe() const {
  const bool v6 = options_.bind_address.find(':') != std::string::npos;
  return "udp " + (v6 ? "[" + options_.bind_address + "]" : options_.bind_address) + ":" +
         std::to_string(bound_port_ != 0 ? bound_port_ : options_.port);
}

core::Status UdpSource::Open() {
  if (core::Status valid = options_.Validate(); !valid.ok()) {
    SetLastError(valid.message());
    SetState(SourceState::kClosed);
    return valid;
  }
  if (fd_ >= 0) return core::Status::Ok();
  datagram_.assign(static_cast<std::size_t>(options_.max_datagram_bytes), 0);
  core::Status bound = TryBind();
  if (!bound.ok()) {
    CountOpenFailure();
    SetLastError(bound.message());
    SetState(SourceState::kReopening);
    next_attempt_us_ = clock_.NowUs() + core::FromSeconds(options_.reopen_period_s);
  }
  return bound;
}

core::Status UdpSource::TryBind() {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV | AI_PASSIVE;
  addrinfo* found = nullptr;
  // Rebinding after an error keeps the port chosen first, where the sender is still sending.
  const std::string port = std::to_string(options_.port != 0 ? options_.port : bound_port_);
  if (const int gai = getaddrinfo(options_.bind_address.c_str(), port.c_str(), &hints, &found);
      gai != 0) {
    return core::UnavailableError(Describe() + ": bad bind address: " + gai_strerror(gai));
  }
  int fd = socket(found->ai_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    const int error = errno;
    freeaddrinfo(found);
    return core::UnavailableError(Describe() + ": socket: " + ErrnoText(error));
  }
  // No SO_REUSEADDR: on UDP it would let a second process share the port and split the stream.
  const int r = bind(fd, found->ai_addr, found->ai_addrlen);
  const int error = errno;
  freeaddrinfo(found);
  if (r != 0) {
    internal::CloseFd(fd);
    return core::UnavailableError(Describe() + ": bind: " + ErrnoText(error));
  }
  sockaddr_storage local{};
  socklen_t len = sizeof(local);
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len) == 0) {
    if (local.ss_family == AF_INET) {
      sockaddr_in v4{};
      std::memcpy(&v4, &local, sizeof(v4));
      bound_port_ = ntohs(v4.sin_port);
    } else if (local.ss_family == AF_INET6) {
      sockaddr_in6 v6{};
      std::memcpy(&v6, &local, sizeof(v6));
      bound_port_ = ntohs(v6.sin6_port);
    }
  }
  fd_ = fd;
  datagram_size_ = 0;
  datagram_pos_ = 0;
  SetState(SourceState::kOpen);
  return core::Status::Ok();
}

void UdpSource::Lose(const std::string& what) {
  CountError();
  internal::CloseFd(fd_);
  SetLastError(Describe() + ": " + what);
  SetState(SourceState::kReopening);
  next_attempt_us_ = clock_.NowUs() + core::FromSeconds(options_.reopen_period_s);
}

IoResult UdpSource::ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) {
  if (buf.empty()) return {0, IoStatus::kTimeout};
  const core::TimeUs deadline_us =
      internal::RealNowUs() + std::max<core::DurationUs>(timeout_us, 0);
  if (fd_ < 0 &&
      !ReopenWhenDue(clock_, deadline_us, &next_attempt_us_,
                     core::FromSeconds(options_.reopen_period_s), [this] { return TryBind(); })) {
    return {0, IoStatus::kClosed};
  }
  if (datagram_pos_ >= datagram_size_) {
    const int revents = internal::WaitFd(fd_, POLLIN, deadline_us);
    if (revents < 0) {
      Lose("poll: " + ErrnoText(errno));
      return {0, IoStatus::kError};
    }
    if (revents == 0) return {0, IoStatus::kTimeout};
    // MSG_TRUNC makes recv return the datagram's full length, so truncation is visible.
    const ssize_t n = recv(fd_, datagram_.data(), datagram_.size(), MSG_TRUNC);
    if (n < 0) {
      const int error = errno;
      if (error == EAGAIN || error == EWOULDBLOCK || error == EINTR) return {0, IoStatus::kTimeout};
      Lose("recv: " + ErrnoText(error));
      return {0, IoStatus::kError};
    }
    if (static_cast<std::size_t>(n) > datagram_.size()) {
      CountError();
      SetLastError(Describe() + ": datagram of " + std::to_string(n) + " bytes truncated to " +
                   std::to_string(datagram_.size()));
    }
    datagram_size_ = std::min(static_cast<std::size_t>(n), datagram_.size());
    datagram_pos_ = 0;
    if (datagram_size_ == 0) return {0, IoStatus::kTimeout};
  }
  const std::size_t n = std::min(buf.size(), datagram_size_ - datagram_pos_);
  std::copy_n(datagram_.begin() + static_cast<std::ptrdiff_t>(datagram_pos_), n, buf.begin());
  datagram_pos_ += n;
  CountIn(n);
  return {n, IoStatus::kData};
}

IoResult UdpSource::Write(std::span<const std::uint8_t> /*data*/, core::DurationUs /*timeout_us*/) {
  return {0, IoStatus::kError};
}

void UdpSource::Close() {
  internal::CloseFd(fd_);
  bound_port_ = 0;
  datagram_size_ = 0;
  datagram_pos_ = 0;
  SetState(SourceState::kClosed);
}

}  // namespace autopilot::drivers
