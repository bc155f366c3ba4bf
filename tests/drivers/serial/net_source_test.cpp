#include "autopilot/drivers/net_source.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace autopilot::drivers {
namespace {

using testing_util::Bytes;
using testing_util::ReadBytes;
using testing_util::ReadUntilState;
using testing_util::ReadUntilStatus;

constexpr core::DurationUs kSecondUs = core::kUsPerSecond;
const std::string kGga =
    "$GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,*76\r\n";

sockaddr_in Loopback(int port) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return addr;
}

int BoundPort(int fd) {
  sockaddr_in addr{};
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  return ntohs(addr.sin_port);
}

// A listening socket on 127.0.0.1:`port` (0: any free port).
int Listen(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const int on = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on));
  sockaddr_in addr = Loopback(port);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || listen(fd, 4) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Accepts one connection, waiting at most 2 s.
int AcceptOne(int listen_fd) {
  pollfd pfd{listen_fd, POLLIN, 0};
  if (poll(&pfd, 1, 2000) != 1) return -1;
  return accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
}

void SendAll(int fd, const std::string& text) {
  ASSERT_EQ(send(fd, text.data(), text.size(), MSG_NOSIGNAL), static_cast<ssize_t>(text.size()));
}

TcpClientOptions FastTcp(int port) {
  TcpClientOptions options;
  options.host = "127.0.0.1";
  options.port = port;
  options.reconnect_min_s = 0.02;
  options.reconnect_max_s = 0.1;
  options.connect_timeout_s = 1.0;
  return options;
}

TEST(TcpClientSourceTest, DeliversBytesAndReconnectsAfterServerRestart) {
  int listen_fd = Listen(0);
  ASSERT_GE(listen_fd, 0);
  const int port = BoundPort(listen_fd);
  core::SteadyClock clock;
  TcpClientSource source(FastTcp(port), clock);
  ASSERT_TRUE(source.Open().ok()) << source.last_error();
  ASSERT_TRUE(ReadUntilState(source, SourceState::kOpen, 2 * kSecondUs)) << source.last_error();
  int conn = AcceptOne(listen_fd);
  ASSERT_GE(conn, 0);
  SendAll(conn, kGga);
  EXPECT_EQ(ReadBytes(source, kGga.size(), 2 * kSecondUs), Bytes(kGga));

  // Client to server (e.g. a configuration sentence).
  EXPECT_EQ(source.Write(Bytes("$PUBX,00*33\r\n"), kSecondUs).status, IoStatus::kData);
  std::array<char, 64> got{};
  EXPECT_EQ(recv(conn, got.data(), got.size(), 0), 13);

  close(conn);  // the phone app restarts its server
  close(listen_fd);
  EXPECT_TRUE(ReadUntilStatus(source, IoStatus::kClosed, 2 * kSecondUs));
  EXPECT_EQ(source.state(), SourceState::kReopening);
  EXPECT_EQ(source.counters().disconnects, 1u);
  EXPECT_NE(source.last_error().find("closed"), std::string::npos) << source.last_error();

  listen_fd = Listen(port);
  ASSERT_GE(listen_fd, 0);
  ASSERT_TRUE(ReadUntilState(source, SourceState::kOpen, 3 * kSecondUs)) << source.last_error();
  conn = AcceptOne(listen_fd);
  ASSERT_GE(conn, 0);
  SendAll(conn, kGga);
  EXPECT_EQ(ReadBytes(source, kGga.size(), 2 * kSecondUs), Bytes(kGga));
  EXPECT_EQ(source.counters().reopens, 1u);
  EXPECT_EQ(source.counters().bytes_in, 2 * kGga.size());
  close(conn);
  close(listen_fd);
}

TEST(TcpClientSourceTest, NoServerAtStartRetriesWithBackoffUntilOneListens) {
  int probe = Listen(0);  // find a free port, then free it
  const int port = BoundPort(probe);
  close(probe);
  core::SteadyClock clock;
  TcpClientSource source(FastTcp(port), clock);
  (void)source.Open();  // loopback may refuse at once or while connecting
  std::array<std::uint8_t, 16> buf{};
  EXPECT_EQ(source.ReadSome(buf, 50'000).status, IoStatus::kClosed);
  EXPECT_TRUE(ReadUntilStatus(source, IoStatus::kClosed, kSecondUs));
  EXPECT_GE(source.counters().open_failures, 1u);
  EXPECT_NE(source.last_error().find("refused"), std::string::npos) << source.last_error();
  EXPECT_NE(source.state(), SourceState::kOpen);

  const int listen_fd = Listen(port);
  ASSERT_GE(listen_fd, 0);
  ASSERT_TRUE(ReadUntilState(source, SourceState::kOpen, 3 * kSecondUs)) << source.last_error();
  EXPECT_EQ(source.counters().reopens, 1u);
  close(listen_fd);
}

TEST(TcpClientSourceTest, SilentServerIsDroppedAfterTheIdleTimeout) {
  const int listen_fd = Listen(0);
  core::SteadyClock clock;
  TcpClientOptions options = FastTcp(BoundPort(listen_fd));
  options.idle_timeout_s = 0.1;
  TcpClientSource source(options, clock);
  const core::TimeUs open_us = clock.NowUs();  // the idle timer starts later, at the connect
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(ReadUntilState(source, SourceState::kOpen, 2 * kSecondUs));
  const int conn = AcceptOne(listen_fd);
  EXPECT_TRUE(ReadUntilStatus(source, IoStatus::kClosed, 2 * kSecondUs));
  EXPECT_GE(clock.NowUs() - open_us, 100'000);
  EXPECT_EQ(source.counters().disconnects, 1u);
  EXPECT_NE(source.last_error().find("silent"), std::string::npos) << source.last_error();
  close(conn);
  close(listen_fd);
}

UdpSourceOptions LoopbackUdp() {
  UdpSourceOptions options;
  options.bind_address = "127.0.0.1";
  options.port = 0;
  options.reopen_period_s = 0.02;
  return options;
}

void SendDatagram(int port, const std::string& text) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);  // a new sender each time
  sockaddr_in to = Loopback(port);
  ASSERT_EQ(sendto(fd, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to)),
            static_cast<ssize_t>(text.size()));
  close(fd);
}

TEST(UdpSourceTest, DatagramsArriveAsOneByteStream) {
  core::SteadyClock clock;
  UdpSource source(LoopbackUdp(), clock);
  ASSERT_TRUE(source.Open().ok()) << source.last_error();
  ASSERT_GT(source.bound_port(), 0);
  const std::string rmc =
      "$GNRMC,083559.00,A,4717.11437,N,00833.91522,E,0.004,77.52,091202,,,A*57\r\n";
  SendDatagram(source.bound_port(), kGga);
  SendDatagram(source.bound_port(), rmc);  // from a restarted sender (new socket, new port)
  // Read in 5-byte pieces: a datagram spans several reads, nothing is lost between them.
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 5> buf{};
  const std::size_t want = kGga.size() + rmc.size();
  for (int i = 0; i < 1000 && got.size() < want; ++i) {
    const IoResult r = source.ReadSome(buf, 20'000);
    EXPECT_LE(r.bytes, buf.size());
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  EXPECT_EQ(got, Bytes(kGga + rmc));
  EXPECT_EQ(source.counters().bytes_in, want);
  EXPECT_EQ(source.Write(Bytes("x"), 1000).status, IoStatus::kError);  // receive-only
}

TEST(UdpSourceTest, OversizedDatagramIsTruncatedAndCounted) {
  core::SteadyClock clock;
  UdpSourceOptions options = LoopbackUdp();
  options.max_datagram_bytes = 64;
  UdpSource source(options, clock);
  ASSERT_TRUE(source.Open().ok());
  const std::string big(100, 'x');
  SendDatagram(source.bound_port(), big);
  EXPECT_EQ(ReadBytes(source, 64, kSecondUs), Bytes(big.substr(0, 64)));
  EXPECT_EQ(source.counters().errors, 1u);
  EXPECT_NE(source.last_error().find("truncated"), std::string::npos);
}

TEST(UdpSourceTest, PortInUseRetriesUntilItIsFree) {
  const int squatter = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr = Loopback(0);
  ASSERT_EQ(bind(squatter, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  core::SteadyClock clock;
  UdpSourceOptions options = LoopbackUdp();
  options.port = BoundPort(squatter);
  UdpSource source(options, clock);
  const core::Status opened = source.Open();
  EXPECT_EQ(opened.code(), core::StatusCode::kUnavailable);
  EXPECT_NE(opened.message().find("in use"), std::string::npos) << opened.ToString();
  EXPECT_EQ(source.state(), SourceState::kReopening);
  close(squatter);
  ASSERT_TRUE(ReadUntilState(source, SourceState::kOpen, 2 * kSecondUs)) << source.last_error();
  EXPECT_EQ(source.counters().reopens, 1u);
  SendDatagram(options.port, kGga);
  EXPECT_EQ(ReadBytes(source, kGga.size(), kSecondUs), Bytes(kGga));
}

}  // namespace
}  // namespace autopilot::drivers
