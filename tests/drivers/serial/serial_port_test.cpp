#include "autopilot/drivers/serial_port.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "autopilot/drivers/pty.hpp"
#include "test_util.hpp"

namespace autopilot::drivers {
namespace {

using testing_util::AllByteValues;
using testing_util::Bytes;
using testing_util::ReadBytes;
using testing_util::ReadUntilState;
using testing_util::ReadUntilStatus;

constexpr core::DurationUs kSecondUs = core::kUsPerSecond;

PtyPair NewPty() {
  core::StatusOr<PtyPair> pair = PtyPair::Create();
  if (!pair.ok()) ADD_FAILURE() << pair.status().ToString();
  return pair.ok() ? std::move(pair).value() : PtyPair();
}

// Points `link` at `target` atomically, as udev re-points /dev/serial/by-id links.
void PointLink(const std::string& link, const std::string& target) {
  const std::string tmp = link + ".new";
  std::filesystem::remove(tmp);
  std::filesystem::create_symlink(target, tmp);
  std::filesystem::rename(tmp, link);
}

SerialPortOptions PortOptions(const std::string& path) {
  SerialPortOptions options;
  options.path = path;
  options.baud = 128000;
  options.reopen_period_s = 0.02;
  return options;
}

TEST(SerialPortTest, ReadsExactBytesAt128000BaudPacedLikeTheWire) {
  PtyPair pty = NewPty();
  ASSERT_TRUE(pty.is_open());
  core::SteadyClock clock;
  SerialPortOptions options = PortOptions(pty.slave_path());
  options.exclusive = false;  // the read-back below opens the slave a second time
  SerialPort port(options, clock);
  ASSERT_TRUE(port.Open().ok()) << port.last_error();
  EXPECT_EQ(port.state(), SourceState::kOpen);
  EXPECT_EQ(testing_util::ReadBackBaud(pty.slave_path()), 128000);

  constexpr std::size_t kBytes = 2560;  // 0.2 s at 128000 baud, 8N1
  const std::vector<std::uint8_t> sent = AllByteValues(kBytes);
  PacedWriterOptions writer_options;
  writer_options.pacing.baud = 128000;
  PacedWriter writer(pty.master_fd(), writer_options);
  const core::TimeUs start_us = clock.NowUs();
  IoResult write_result;
  std::thread feeder([&] { write_result = writer.WriteRealTime(sent, clock, 5 * kSecondUs); });

  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 1024> buf{};
  int reads_with_data = 0;
  while (got.size() < kBytes && clock.NowUs() - start_us < 5 * kSecondUs) {
    const IoResult r = port.ReadSome(buf, 50'000);
    if (r.status == IoStatus::kData) ++reads_with_data;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  const core::DurationUs elapsed_us = clock.NowUs() - start_us;
  feeder.join();

  EXPECT_EQ(write_result.status, IoStatus::kData);
  EXPECT_EQ(write_result.bytes, kBytes);
  ASSERT_EQ(got.size(), kBytes);
  EXPECT_EQ(got, sent);  // raw: XON/XOFF, CR, LF, ^C, ^D and 0xff pass untouched
  // N bytes of 10 bits cannot arrive sooner than N * 10 / baud (lower bound only).
  EXPECT_GE(elapsed_us, static_cast<core::DurationUs>(kBytes) * 10 * kSecondUs / 128000);
  EXPECT_GT(reads_with_data, 1);  // streamed, not one burst
  EXPECT_EQ(port.counters().bytes_in, kBytes);
  EXPECT_EQ(port.counters().errors, 0u);
  std::printf("[ figures  ] %zu bytes at 128000 baud in %.3f s (line time %.3f s), %d reads\n",
              kBytes, core::ToSeconds(elapsed_us), static_cast<double>(kBytes) * 10 / 128000,
              reads_with_data);
}

TEST(SerialPortTest, WritesReachTheDevice) {
  PtyPair pty = NewPty();
  core::SteadyClock clock;
  SerialPort port(PortOptions(pty.slave_path()), clock);
  ASSERT_TRUE(port.Open().ok());
  const std::vector<std::uint8_t> command = {0xa5, 0x60};  // X4 "start scan"
  const IoResult w = port.Write(command, 100'000);
  EXPECT_EQ(w.status, IoStatus::kData);
  EXPECT_EQ(w.bytes, 2u);
  std::array<std::uint8_t, 16> buf{};
  const IoResult r = pty.ReadMaster(buf, kSecondUs);
  ASSERT_EQ(r.status, IoStatus::kData);
  EXPECT_EQ(std::vector<std::uint8_t>(buf.begin(), buf.begin() + 2), command);
  EXPECT_EQ(port.counters().bytes_out, 2u);
  EXPECT_TRUE(port.Flush(FlushQueue::kBoth).ok());
}

// A pty has no modem lines: Linux answers TIOCMBIS/TIOCMBIC with ENOTTY. SetDtr reports that as
// FailedPrecondition and the port keeps working.
TEST(SerialPortTest, DtrOnAPtyFailsGracefully) {
  PtyPair pty = NewPty();
  core::SteadyClock clock;
  SerialPortOptions options = PortOptions(pty.slave_path());
  options.dtr = DtrAtOpen::kAssert;
  SerialPort port(options, clock);
  ASSERT_TRUE(port.Open().ok());  // DTR failure at open is reported, not fatal
  EXPECT_EQ(port.state(), SourceState::kOpen);
  EXPECT_NE(port.last_error().find("DTR"), std::string::npos) << port.last_error();

  const core::Status set = port.SetDtr(false);
  EXPECT_EQ(set.code(), core::StatusCode::kFailedPrecondition) << set.ToString();
  EXPECT_NE(set.message().find("DTR"), std::string::npos);
  EXPECT_EQ(port.state(), SourceState::kOpen);

  ASSERT_EQ(pty.WriteMaster(Bytes("ok"), kSecondUs).status, IoStatus::kData);
  EXPECT_EQ(ReadBytes(port, 2, kSecondUs), Bytes("ok"));
}

TEST(SerialPortTest, ReopensWhenTheDeviceDisappearsAndReappears) {
  const std::string dir = testing_util::MakeTempDir("serial_reopen");
  const std::string link = dir + "/ttyLIDAR";
  PtyPair first = NewPty();
  PointLink(link, first.slave_path());
  core::SteadyClock clock;
  SerialPort port(PortOptions(link), clock);
  ASSERT_TRUE(port.Open().ok()) << port.last_error();
  ASSERT_EQ(first.WriteMaster(Bytes("first"), kSecondUs).status, IoStatus::kData);
  EXPECT_EQ(ReadBytes(port, 5, kSecondUs), Bytes("first"));

  first.Close();  // the adapter is pulled
  EXPECT_TRUE(ReadUntilStatus(port, IoStatus::kClosed, 2 * kSecondUs));
  EXPECT_EQ(port.state(), SourceState::kReopening);
  EXPECT_EQ(port.counters().disconnects, 1u);
  EXPECT_NE(port.last_error().find(link), std::string::npos) << port.last_error();

  PtyPair second = NewPty();  // plugged back in: a new tty behind the same link
  PointLink(link, second.slave_path());
  ASSERT_TRUE(ReadUntilState(port, SourceState::kOpen, 3 * kSecondUs)) << port.last_error();
  EXPECT_EQ(testing_util::ReadBackBaud(second.slave_path()), 128000);  // settings re-applied
  ASSERT_EQ(second.WriteMaster(Bytes("second"), kSecondUs).status, IoStatus::kData);
  EXPECT_EQ(ReadBytes(port, 6, kSecondUs), Bytes("second"));
  EXPECT_EQ(port.counters().reopens, 1u);
  EXPECT_EQ(port.counters().bytes_in, 11u);
  std::filesystem::remove_all(dir);
}

TEST(SerialPortTest, MissingDeviceAtStartIsAClearErrorThenOpensWhenItAppears) {
  const std::string dir = testing_util::MakeTempDir("serial_missing");
  const std::string link = dir + "/ttyGNSS";
  core::SteadyClock clock;
  SerialPort port(PortOptions(link), clock);
  const core::Status opened = port.Open();
  EXPECT_EQ(opened.code(), core::StatusCode::kNotFound);
  EXPECT_NE(opened.message().find(link), std::string::npos) << opened.ToString();
  EXPECT_EQ(port.state(), SourceState::kReopening);
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(port.ReadSome(buf, 30'000).status, IoStatus::kClosed);
  EXPECT_EQ(port.Write(Bytes("x"), 1000).status, IoStatus::kClosed);
  EXPECT_GE(port.counters().open_failures, 1u);

  PtyPair pty = NewPty();
  PointLink(link, pty.slave_path());
  ASSERT_TRUE(ReadUntilState(port, SourceState::kOpen, 3 * kSecondUs)) << port.last_error();
  EXPECT_EQ(port.counters().reopens, 1u);
  ASSERT_EQ(pty.WriteMaster(Bytes("$GN"), kSecondUs).status, IoStatus::kData);
  EXPECT_EQ(ReadBytes(port, 3, kSecondUs), Bytes("$GN"));
  std::filesystem::remove_all(dir);
}

TEST(SerialPortTest, NotATtyIsRejectedWithTheReason) {
  core::SteadyClock clock;
  SerialPort port(PortOptions("/dev/null"), clock);
  const core::Status opened = port.Open();
  EXPECT_EQ(opened.code(), core::StatusCode::kUnavailable);
  EXPECT_NE(opened.message().find("not a tty"), std::string::npos) << opened.ToString();
}

TEST(SerialPortTest, CloseStopsReadingAndReopening) {
  PtyPair pty = NewPty();
  core::SteadyClock clock;
  SerialPort port(PortOptions(pty.slave_path()), clock);
  ASSERT_TRUE(port.Open().ok());
  port.Close();
  EXPECT_EQ(port.state(), SourceState::kClosed);
  std::array<std::uint8_t, 8> buf{};
  const core::TimeUs before_us = clock.NowUs();
  EXPECT_EQ(port.ReadSome(buf, kSecondUs).status, IoStatus::kClosed);
  EXPECT_LT(clock.NowUs() - before_us, kSecondUs / 2);  // returns at once, does not wait
  EXPECT_EQ(port.counters().reopens, 0u);
}

TEST(SerialPortTest, EmptyBufferAndTimeout) {
  PtyPair pty = NewPty();
  core::SteadyClock clock;
  SerialPort port(PortOptions(pty.slave_path()), clock);
  ASSERT_TRUE(port.Open().ok());
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(port.ReadSome(std::span<std::uint8_t>(), 0).status, IoStatus::kTimeout);
  const core::TimeUs before_us = clock.NowUs();
  EXPECT_EQ(port.ReadSome(buf, 20'000).status, IoStatus::kTimeout);
  EXPECT_GE(clock.NowUs() - before_us, 20'000);  // it did wait the timeout
  EXPECT_EQ(port.ReadSome(buf, -5).status, IoStatus::kTimeout);
}

}  // namespace
}  // namespace autopilot::drivers
