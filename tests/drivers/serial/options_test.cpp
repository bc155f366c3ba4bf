// Bad Options are rejected by Validate with a reason that names the field; Open() refuses them
// and leaves the source closed (no retries on a configuration error).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>

#include "autopilot/drivers/byte_pacer.hpp"
#include "autopilot/drivers/net_source.hpp"
#include "autopilot/drivers/pty.hpp"
#include "autopilot/drivers/serial_port.hpp"

namespace autopilot::drivers {
namespace {

void ExpectRejected(const core::Status& status, const std::string& reason) {
  EXPECT_EQ(status.code(), core::StatusCode::kInvalidArgument) << status.ToString();
  EXPECT_NE(status.message().find(reason), std::string::npos)
      << "'" << status.message() << "' does not say '" << reason << "'";
}

TEST(ByteSourceOptionsTest, SerialPort) {
  SerialPortOptions ok;
  ok.path = "/dev/ttyUSB0";
  EXPECT_TRUE(ok.Validate().ok());
  SerialPortOptions o = ok;
  o.path = "";
  ExpectRejected(o.Validate(), "path is empty");
  o = ok;
  o.baud = 0;
  ExpectRejected(o.Validate(), "baud 0");
  o.baud = -9600;
  ExpectRejected(o.Validate(), "baud -9600");
  o.baud = 128000;  // non-standard rates are fine
  EXPECT_TRUE(o.Validate().ok());
  o.reopen_period_s = 0.0;
  ExpectRejected(o.Validate(), "reopen_period_s");
  o.reopen_period_s = std::nan("");
  ExpectRejected(o.Validate(), "reopen_period_s");
}

TEST(ByteSourceOptionsTest, OpenRefusesBadOptionsAndStaysClosed) {
  core::SteadyClock clock;
  SerialPortOptions o;
  o.path = "/dev/ttyUSB0";
  o.baud = 0;
  SerialPort port(o, clock);
  ExpectRejected(port.Open(), "baud 0");
  EXPECT_EQ(port.state(), SourceState::kClosed);
  std::array<std::uint8_t, 4> buf{};
  EXPECT_EQ(port.ReadSome(buf, 1000).status, IoStatus::kClosed);
  EXPECT_EQ(port.counters().open_failures, 0u);

  TcpClientOptions t;
  t.port = 0;
  TcpClientSource tcp(t, clock);
  ExpectRejected(tcp.Open(), "port");
  EXPECT_EQ(tcp.state(), SourceState::kClosed);

  UdpSourceOptions u;
  u.max_datagram_bytes = 10;
  UdpSource udp(u, clock);
  ExpectRejected(udp.Open(), "max_datagram_bytes 10");
  EXPECT_EQ(udp.state(), SourceState::kClosed);
}

TEST(ByteSourceOptionsTest, TcpClient) {
  TcpClientOptions ok;
  EXPECT_TRUE(ok.Validate().ok());
  TcpClientOptions o = ok;
  o.host = "";
  ExpectRejected(o.Validate(), "host is empty");
  o = ok;
  o.port = 70000;
  ExpectRejected(o.Validate(), "port outside [1, 65535]");
  o = ok;
  o.connect_timeout_s = 0;
  ExpectRejected(o.Validate(), "connect_timeout_s");
  o = ok;
  o.reconnect_min_s = 2;
  o.reconnect_max_s = 1;
  ExpectRejected(o.Validate(), "reconnect_max_s");
  o = ok;
  o.idle_timeout_s = -1;
  ExpectRejected(o.Validate(), "idle_timeout_s");
}

TEST(ByteSourceOptionsTest, UdpSource) {
  UdpSourceOptions ok;
  EXPECT_TRUE(ok.Validate().ok());
  UdpSourceOptions o = ok;
  o.bind_address = "";
  ExpectRejected(o.Validate(), "bind_address is empty");
  o = ok;
  o.port = -1;
  ExpectRejected(o.Validate(), "port outside [0, 65535]");
  o = ok;
  o.max_datagram_bytes = 70000;
  ExpectRejected(o.Validate(), "max_datagram_bytes 70000");
  o = ok;
  o.reopen_period_s = 100;
  ExpectRejected(o.Validate(), "reopen_period_s");
}

TEST(ByteSourceOptionsTest, PacerAndWriter) {
  EXPECT_TRUE(BytePacerOptions{}.Validate().ok());
  ExpectRejected(BytePacerOptions{0, 10}.Validate(), "baud 0");
  ExpectRejected(BytePacerOptions{128000, 5}.Validate(), "bits_per_byte 5");
  PacedWriterOptions w;
  EXPECT_TRUE(w.Validate().ok());
  w.max_queue_bytes = 0;
  ExpectRejected(w.Validate(), "max_queue_bytes");
  w.max_queue_bytes = 10;
  w.min_write_interval_us = -1;
  ExpectRejected(w.Validate(), "min_write_interval_us -1");
  w.min_write_interval_us = 1000;
  w.pacing.baud = 20'000'000;
  ExpectRejected(w.Validate(), "baud 20000000");
}

}  // namespace
}  // namespace autopilot::drivers
