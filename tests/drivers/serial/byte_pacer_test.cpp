#include "autopilot/drivers/byte_pacer.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <vector>

#include "autopilot/drivers/pty.hpp"
#include "test_util.hpp"

namespace autopilot::drivers {
namespace {

BytePacerOptions X4Line() { return BytePacerOptions{128000, 10}; }  // 78.125 us a byte

TEST(BytePacerTest, ByteIsDueWhenItsLastBitLeft) {
  BytePacer pacer(X4Line());
  pacer.Enqueue(1000, 0);
  EXPECT_EQ(pacer.Due(0), 0u);
  EXPECT_EQ(pacer.Due(78), 0u);
  EXPECT_EQ(pacer.Due(79), 1u);  // ceil(78.125)
  EXPECT_EQ(pacer.NextDueUs(0), 79);
  EXPECT_EQ(pacer.Due(10'000), 128u);  // 128 * 78.125 = 10000 exactly
  EXPECT_EQ(pacer.Due(10'078), 128u);
  EXPECT_EQ(pacer.Due(10'079), 129u);
  pacer.MarkSent(128, 10'000);
  EXPECT_EQ(pacer.queued(), 872u);
  EXPECT_EQ(pacer.Due(10'000), 0u);
  EXPECT_EQ(pacer.NextDueUs(10'000), 10'079);
  EXPECT_EQ(pacer.DurationForBytesUs(12'800), 1'000'000);
}

TEST(BytePacerTest, IdleLineRestartsAtTheNextEnqueue) {
  BytePacer pacer(X4Line());
  pacer.Enqueue(10, 0);
  pacer.MarkSent(10, 5'000);
  EXPECT_EQ(pacer.queued(), 0u);
  pacer.Enqueue(10, 1'000'000);
  EXPECT_EQ(pacer.Due(1'000'781), 9u);  // byte 10 ends at ceil(781.25) = 782
  EXPECT_EQ(pacer.Due(1'000'782), 10u);
}

TEST(BytePacerTest, BytesQueuedWhileBusyFollowBackToBack) {
  BytePacer pacer(X4Line());
  pacer.Enqueue(128, 0);
  pacer.Enqueue(128, 5'000);  // while the first burst is still on the line
  EXPECT_EQ(pacer.Due(20'000), 256u);
  EXPECT_EQ(pacer.Due(19'999), 255u);
}

TEST(BytePacerTest, MarkSentIsClampedAndTimeNeverGoesBack) {
  BytePacer pacer(X4Line());
  pacer.Enqueue(100, 0);
  pacer.MarkSent(50, 1'000);  // only 12 are due at 1 ms
  EXPECT_EQ(pacer.queued(), 88u);
  EXPECT_EQ(pacer.Due(500), 0u);  // 500 us counts as 1 ms: the 12 already left
  EXPECT_EQ(pacer.Due(2'000), 13u);
}

// Hours of a 115200-baud stream in uneven steps: the count stays exact (the epoch rebases).
TEST(BytePacerTest, LongStreamsStayExact) {
  BytePacer pacer(BytePacerOptions{115200, 10});
  pacer.Enqueue(std::size_t{1} << 40, 0);
  std::uint64_t sent = 0;
  core::TimeUs t_us = 0;
  for (int i = 0; i < 200'000; ++i) {
    t_us += 997 + (i % 7) * 50'000'000;  // jumps up to 5 min: about a year in all
    const std::size_t due = pacer.Due(t_us);
    pacer.MarkSent(due, t_us);
    sent += due;
  }
  // floor(t * baud / (bits * 1e6)), computed independently.
  const auto expected = static_cast<std::uint64_t>(t_us / 1'000'000) * 11'520 +
                        static_cast<std::uint64_t>((t_us % 1'000'000) * 115'200 / 10'000'000);
  EXPECT_EQ(sent, expected);
}

TEST(PacedWriterTest, PumpWritesOnlyWhatTheLineHasSentByNow) {
  std::array<int, 2> fds{};
  ASSERT_EQ(pipe2(fds.data(), O_NONBLOCK | O_CLOEXEC), 0);
  PacedWriterOptions options;
  options.pacing = X4Line();
  PacedWriter writer(fds[1], options);
  const std::vector<std::uint8_t> data = testing_util::AllByteValues(1000);
  EXPECT_EQ(writer.Enqueue(data, 0), 1000u);

  IoResult r = writer.Pump(5'000);  // 5000 / 78.125 = 64 bytes
  EXPECT_EQ(r.status, IoStatus::kData);
  EXPECT_EQ(r.bytes, 64u);
  EXPECT_EQ(writer.Pump(5'000).status, IoStatus::kTimeout);
  std::array<std::uint8_t, 2048> buf{};
  ASSERT_EQ(read(fds[0], buf.data(), buf.size()), 64);
  EXPECT_TRUE(std::equal(data.begin(), data.begin() + 64, buf.begin()));

  r = writer.Pump(1'000'000);
  EXPECT_EQ(r.bytes, 936u);
  ASSERT_EQ(read(fds[0], buf.data(), buf.size()), 936);
  EXPECT_TRUE(std::equal(data.begin() + 64, data.end(), buf.begin()));
  EXPECT_EQ(writer.counters().bytes_written, 1000u);
  EXPECT_EQ(writer.queued(), 0u);
  close(fds[0]);
  close(fds[1]);
}

TEST(PacedWriterTest, QueueIsBoundedAndVirtualClocksAreRefused) {
  std::array<int, 2> fds{};
  ASSERT_EQ(pipe2(fds.data(), O_NONBLOCK | O_CLOEXEC), 0);
  PacedWriterOptions options;
  options.max_queue_bytes = 100;
  PacedWriter writer(fds[1], options);
  EXPECT_EQ(writer.Enqueue(testing_util::AllByteValues(150), 0), 100u);
  EXPECT_EQ(writer.counters().bytes_dropped, 50u);
  core::VirtualClock virtual_clock;
  EXPECT_EQ(writer.WriteRealTime(testing_util::AllByteValues(4), virtual_clock, 1000).status,
            IoStatus::kError);
  close(fds[0]);
  close(fds[1]);
}

TEST(PacedWriterTest, FullReaderIsBackpressureNotLoss) {
  std::array<int, 2> fds{};
  ASSERT_EQ(pipe2(fds.data(), O_NONBLOCK | O_CLOEXEC), 0);
  ASSERT_GE(fcntl(fds[1], F_SETPIPE_SZ, 4096), 4096);
  const int capacity = fcntl(fds[1], F_GETPIPE_SZ);
  PacedWriterOptions options;
  PacedWriter writer(fds[1], options);
  const auto n = static_cast<std::size_t>(capacity) + 1000;
  writer.Enqueue(testing_util::AllByteValues(n), 0);
  const IoResult r = writer.Pump(100'000'000);
  EXPECT_EQ(r.bytes, static_cast<std::size_t>(capacity));
  EXPECT_EQ(writer.queued(), 1000u);
  EXPECT_EQ(writer.counters().write_errors, 0u);
  std::vector<std::uint8_t> buf(n);
  ASSERT_EQ(read(fds[0], buf.data(), buf.size()), capacity);
  EXPECT_EQ(writer.Pump(100'000'000).bytes, 1000u);
  close(fds[0]);
  close(fds[1]);
}

}  // namespace
}  // namespace autopilot::drivers
