#pragma once
// Network ByteSources for NMEA (and other byte streams) sent by a phone or a GNSS bridge:
// TcpClientSource connects to host:port and reconnects with exponential back-off when the
// connection fails, the peer closes it, or it stays silent longer than idle_timeout_s;
// UdpSource binds a port and hands out datagram payloads as a byte stream.
// Units: ports 1-65535; periods in s (Options), timeouts in us (calls).
// Thread-safety: as ByteSource (one user thread; state/counters/last_error from any thread).
// Clock: back-off, reopen and idle schedules run on the clock given at construction (it must
// outlive the source); waits inside one call are real time and bounded by the call's timeout.
// Edges: TcpClientSource::Open() only starts a non-blocking connect (state kReopening until it
// completes inside ReadSome); a host name (not a numeric address) is resolved with a blocking
// lookup at each attempt. A UDP datagram longer than max_datagram_bytes is truncated and counted
// as an error; UdpSource is receive-only (Write returns kError).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/byte_source.hpp"

namespace autopilot::drivers {

struct TcpClientOptions {
  std::string host = "127.0.0.1";  // numeric IPv4/IPv6 address or a host name; non-empty
  int port = 10110;                // server port, in [1, 65535] (10110: NMEA-0183 over IP)
  double connect_timeout_s = 2.0;  // a connect not done by then fails, s, in (0, 60]
  double reconnect_min_s = 0.1;    // first back-off after a failure or loss, s, in (0, 60]
  double reconnect_max_s = 5.0;    // back-off doubles up to this, s, in [reconnect_min_s, 600]
  double idle_timeout_s = 0.0;     // silent this long -> drop and reconnect, s; 0 = never, >= 0
  core::Status Validate() const;
};

class TcpClientSource final : public ByteSource {
 public:
  TcpClientSource(TcpClientOptions options, const core::Clock& clock);
  ~TcpClientSource() override;
  TcpClientSource(const TcpClientSource&) = delete;
  TcpClientSource& operator=(const TcpClientSource&) = delete;

  // Validates the options and starts the first connect. InvalidArgument leaves the source kClosed;
  // Unavailable (address does not resolve, socket fails) leaves it retrying.
  core::Status Open();
  IoResult ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) override;
  IoResult Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) override;
  void Close() override;
  std::string Describe() const override;

 private:
  core::Status StartConnect();
  // Completes a pending connect, waiting until `deadline_us` (real time); true when open.
  bool FinishConnect(core::TimeUs deadline_us);
  void Fail(const std::string& what);  // failed attempt: schedule the next one with back-off
  void Lose(IoStatus why, const std::string& what);

  TcpClientOptions options_;
  const core::Clock& clock_;
  int fd_ = -1;
  bool connecting_ = false;
  bool retrying_ = false;  // the next successful connect counts as a reopen
  core::TimeUs connect_started_us_ = 0;
  core::TimeUs next_attempt_us_ = 0;
  core::TimeUs last_rx_us_ = 0;
  core::DurationUs backoff_us_ = 0;
};

struct UdpSourceOptions {
  std::string bind_address = "0.0.0.0";  // numeric IPv4/IPv6 address to bind; non-empty
  int port = 10110;                      // local port, in [0, 65535]; 0 = any free port (tests)
  int max_datagram_bytes = 2048;         // larger datagrams are truncated, bytes, [64, 65507]
  double reopen_period_s = 1.0;          // rebind period after a socket error, s, in [0.001, 60]
  core::Status Validate() const;
};

class UdpSource final : public ByteSource {
 public:
  UdpSource(UdpSourceOptions options, const core::Clock& clock);
  ~UdpSource() override;
  UdpSource(const UdpSource&) = delete;
  UdpSource& operator=(const UdpSource&) = delete;

  // Validates the options and binds. InvalidArgument leaves the source kClosed; a bind failure
  // (port in use) returns Unavailable and leaves it retrying.
  core::Status Open();
  IoResult ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) override;
  IoResult Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) override;
  void Close() override;
  std::string Describe() const override;

  // The bound port (the chosen one when Options::port is 0); 0 when not bound.
  int bound_port() const { return bound_port_; }

 private:
  core::Status TryBind();
  void Lose(const std::string& what);

  UdpSourceOptions options_;
  const core::Clock& clock_;
  int fd_ = -1;
  int bound_port_ = 0;
  core::TimeUs next_attempt_us_ = 0;
  std::vector<std::uint8_t> datagram_;  // the current datagram's payload...
  std::size_t datagram_size_ = 0;       // ...of this many bytes...
  std::size_t datagram_pos_ = 0;        // ...of which this many were handed out
};

}  // namespace autopilot::drivers
