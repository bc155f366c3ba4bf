// X4PacketParser and X4ScanAssembler on hand-built packets: decode, timing, damage, recovery.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"
#include "x4_test_util.hpp"

namespace autopilot::drivers {
namespace {

using x4_test::AngleField;
using x4_test::Bytes;
using x4_test::MakePacket;

constexpr double kByteUs = 78.125;  // 10 bits at 128000 baud
constexpr double kPi = 3.14159265358979323846;

// The spec's example header "28 E5 6F BD 79": 40 samples from 223.78125 to 243.46875 deg,
// the first `sample`, then rising by `step` (all equal samples would let the XOR check code of
// a cut packet cancel out by chance far more often than on real data).
Bytes SpecExamplePacket(std::uint16_t sample = 0x6FE5, std::uint16_t step = 0) {
  std::vector<std::uint16_t> samples(40);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    samples[i] = static_cast<std::uint16_t>(sample + i * step);
  }
  return MakePacket(0x00, 0x6FE5, 0x79BD, samples);
}

double SpecCorrectionDeg(double d_mm) {
  return d_mm == 0.0 ? 0.0 : std::atan(21.8 * (155.3 - d_mm) / (155.3 * d_mm)) * 180.0 / kPi;
}

TEST(X4PacketParser, DecodesTheSpecZeroPacket) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  const Bytes zero = {0xAA, 0x55, 0x01, 0x01, 0x53, 0xAE, 0x53, 0xAE, 0xAB, 0x54, 0x00, 0x00};
  parser.Feed(zero, 10'000, &packets);
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_TRUE(packets[0].start_of_revolution);
  EXPECT_EQ(packets[0].device_frequency_hz, 0.0);  // CT = 1: no frequency reported
  ASSERT_EQ(packets[0].samples.size(), 1u);
  EXPECT_DOUBLE_EQ(packets[0].samples[0].raw_angle_deg, 22313.0 / 64.0);
  EXPECT_DOUBLE_EQ(packets[0].samples[0].device_angle_deg, 22313.0 / 64.0);  // d = 0: none
  EXPECT_EQ(packets[0].samples[0].range_m, 0.0);
  EXPECT_EQ(parser.counters().packets, 1u);
  EXPECT_EQ(parser.counters().zero_packets, 1u);
  EXPECT_EQ(parser.counters().skipped_bytes, 0u);
  EXPECT_EQ(parser.counters().bytes, 12u);
}

TEST(X4PacketParser, InterpolatesAndCorrectsTheSpecExample) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  parser.Feed(SpecExamplePacket(), 1'000'000, &packets);
  ASSERT_EQ(packets.size(), 1u);
  const X4Packet& p = packets[0];
  EXPECT_FALSE(p.start_of_revolution);
  ASSERT_EQ(p.samples.size(), 40u);
  const double fsa = 14322.0 / 64.0, lsa = 15582.0 / 64.0;
  const double corr = SpecCorrectionDeg(7161.25);
  EXPECT_NEAR(corr, -7.8, 0.1);
  for (int i = 0; i < 40; ++i) {
    const double raw = fsa + i * (lsa - fsa) / 39.0;
    EXPECT_NEAR(p.samples[static_cast<std::size_t>(i)].raw_angle_deg, raw, 1e-9);
    EXPECT_NEAR(p.samples[static_cast<std::size_t>(i)].device_angle_deg, raw + corr, 1e-9);
    EXPECT_DOUBLE_EQ(p.samples[static_cast<std::size_t>(i)].range_m, 7.16125);
  }
}

TEST(X4PacketParser, AnglesWrapAcross360) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  // 350 -> 10 deg: diff = 10 - 350 + 360 = 20 over 5 samples; no return, so no correction.
  parser.Feed(MakePacket(0, AngleField(350.0), AngleField(10.0), {0, 0, 0, 0, 0}), 0, &packets);
  ASSERT_EQ(packets.size(), 1u);
  const double expected[] = {350.0, 355.0, 0.0, 5.0, 10.0};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(packets[0].samples[i].device_angle_deg, expected[i], 1e-9) << i;
  }
}

TEST(X4PacketParser, SampleTimesFollowTheByteTiming) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  const Bytes pkt = SpecExamplePacket();  // 90 bytes
  parser.Feed(pkt, 1'000'000, &packets);
  ASSERT_EQ(packets.size(), 1u);
  // First byte arrived 89 byte times before the last; its first bit left one byte time earlier,
  // right after the last sample; the samples are 200 us apart at 5 kHz.
  const double send_start = 1e6 - 89 * kByteUs - kByteUs;
  EXPECT_EQ(packets[0].first_byte_time_us, std::llround(1e6 - 89 * kByteUs));
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(packets[0].samples[static_cast<std::size_t>(i)].time_us,
              std::llround(send_start - (39 - i) * 200.0))
        << i;
  }

  // The same bytes one at a time, each stamped with its own arrival, decode to the same times.
  X4PacketParser bytewise;
  std::vector<X4Packet> packets2;
  for (std::size_t k = 0; k < pkt.size(); ++k) {
    const double arrival = 2e6 - static_cast<double>(pkt.size() - 1 - k) * kByteUs;
    bytewise.Feed({&pkt[k], 1}, std::llround(arrival), &packets2);
  }
  ASSERT_EQ(packets2.size(), 1u);
  for (std::size_t i = 0; i < 40; ++i) {
    EXPECT_NEAR(static_cast<double>(packets2[0].samples[i].time_us - packets[0].samples[i].time_us),
                1e6, 1.0);
  }
}

TEST(X4PacketParser, QueuedPacketContinuesTheSampleClock) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  const Bytes a = SpecExamplePacket();
  const Bytes zero = MakePacket(0x01, AngleField(0.0), AngleField(0.0), {4000});
  parser.Feed(a, 1'000'000, &packets);
  // Back to back: the zero packet waited for the line, so its sample follows a's last by 200 us.
  parser.Feed(zero, std::llround(1e6 + 12 * kByteUs), &packets);
  // After a gap on the line the packet left when ready: its time comes from the line.
  parser.Feed(zero, 1'100'000, &packets);
  ASSERT_EQ(packets.size(), 3u);
  EXPECT_EQ(packets[1].samples[0].time_us, packets[0].samples[39].time_us + 200);
  EXPECT_EQ(packets[2].samples[0].time_us, std::llround(1.1e6 - 11 * kByteUs - kByteUs));
}

TEST(X4PacketParser, NextPacketDatesAPacketQueuedBehindGarbage) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  Bytes stream(20, 0x00);  // e.g. the rest of a damaged packet, then the zero packet
  const Bytes zero = MakePacket(0x01, AngleField(0.0), AngleField(0.0), {4000});
  stream.insert(stream.end(), zero.begin(), zero.end());
  parser.Feed(stream, 1'000'000, &packets);
  EXPECT_TRUE(packets.empty());
  // The next packet left after a pause: it was not queued, and the zero sample precedes its
  // first sample by one period.
  const Bytes next = SpecExamplePacket();
  parser.Feed(next, 1'010'000, &packets);
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_FALSE(packets[0].time_is_upper_bound);
  EXPECT_FALSE(packets[1].time_is_upper_bound);
  EXPECT_EQ(packets[0].samples[0].time_us, packets[1].samples[0].time_us - 200);
  EXPECT_LT(packets[0].samples[0].time_us, std::llround(1e6 - 12 * kByteUs));
}

TEST(X4PacketParser, ResyncsAfterGarbage) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  Bytes stream = {0x00, 0xAA, 0x13, 0x55, 0xA5, 0x5A, 0xFF, 0xAA};  // looks like headers, is not
  const Bytes pkt = SpecExamplePacket();
  stream.insert(stream.end(), pkt.begin(), pkt.end());
  parser.Feed(stream, 0, &packets);
  // Right behind garbage on a busy line: held until the next packet dates it, or Flush.
  EXPECT_EQ(packets.size(), 0u);
  parser.Flush(&packets);
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_TRUE(packets[0].time_is_upper_bound);
  EXPECT_EQ(parser.counters().skipped_bytes, 8u);
  EXPECT_EQ(parser.counters().resyncs, 1u);
  EXPECT_EQ(parser.counters().bytes, stream.size());
}

TEST(X4PacketParser, FlippedByteLosesOnlyThatPacket) {
  for (std::size_t flip = 0; flip < 90; ++flip) {
    X4PacketParser parser;
    std::vector<X4Packet> packets;
    const Bytes p1 = SpecExamplePacket(0x1000, 3), p3 = SpecExamplePacket(0x3000, 7);
    Bytes p2 = SpecExamplePacket(0x2000, 5);
    p2[flip] ^= 0x10;
    Bytes stream = p1;
    stream.insert(stream.end(), p2.begin(), p2.end());
    stream.insert(stream.end(), p3.begin(), p3.end());
    parser.Feed(stream, 0, &packets);
    parser.Flush(&packets);
    ASSERT_EQ(packets.size(), 2u) << "flip " << flip;
    EXPECT_DOUBLE_EQ(packets[0].samples[0].range_m, 0x1000 / 4000.0);
    EXPECT_DOUBLE_EQ(packets[1].samples[0].range_m, 0x3000 / 4000.0);
    EXPECT_EQ(parser.counters().skipped_bytes, 90u) << "flip " << flip;
    EXPECT_GE(parser.counters().bad_checksum + parser.counters().bad_packets, flip < 2 ? 0u : 1u);
    EXPECT_EQ(parser.counters().resyncs, 1u);
  }
}

TEST(X4PacketParser, CutPacketLosesOnlyThatPacket) {
  for (std::size_t cut = 1; cut < 90; cut += 7) {
    X4PacketParser parser;
    std::vector<X4Packet> packets;
    const Bytes p1 = SpecExamplePacket(0x1000, 3), p2 = SpecExamplePacket(0x2000, 5);
    const Bytes p3 = SpecExamplePacket(0x3000, 7);
    Bytes stream = p1;
    stream.insert(stream.end(), p2.begin(), p2.begin() + static_cast<std::ptrdiff_t>(cut));
    stream.insert(stream.end(), p3.begin(), p3.end());
    stream.insert(stream.end(), p1.begin(), p1.end());
    // Cut into odd chunks too.
    for (std::size_t i = 0; i < stream.size(); i += 13) {
      parser.Feed(std::span(stream).subspan(i, std::min<std::size_t>(13, stream.size() - i)),
                  static_cast<core::TimeUs>(i * 100), &packets);
    }
    parser.Flush(&packets);
    ASSERT_EQ(packets.size(), 3u) << "cut " << cut;
    EXPECT_DOUBLE_EQ(packets[1].samples[0].range_m, 0x3000 / 4000.0);
    EXPECT_EQ(parser.counters().skipped_bytes, cut);
  }
}

TEST(X4PacketParser, FalseHeaderDelaysButLosesNothing) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  // A false header claiming 120 samples holds 250 bytes; the packets inside come out after.
  Bytes stream = {0xAA, 0x55, 0x00, 120, 0x01, 0x00, 0x01, 0x00, 0x00, 0x00};
  for (int i = 0; i < 4; ++i) {
    const Bytes p = SpecExamplePacket(static_cast<std::uint16_t>(0x1000 * (i + 1)), 11);
    stream.insert(stream.end(), p.begin(), p.end());
  }
  parser.Feed(stream, 0, &packets);
  parser.Flush(&packets);
  ASSERT_EQ(packets.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(packets[i].samples[0].range_m, 0x1000 * (static_cast<double>(i) + 1) / 4000);
  }
  EXPECT_EQ(parser.counters().bad_checksum, 1u);
  EXPECT_EQ(parser.counters().skipped_bytes, 10u);
}

TEST(X4PacketParser, RejectsBadLengthsAndCheckBits) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  Bytes lsn0 = MakePacket(0, AngleField(1.0), AngleField(2.0), {});
  Bytes check_bit = MakePacket(0, 0x0100, AngleField(2.0), {100, 200});  // FSA bit 0 clear
  Bytes too_long = MakePacket(0, AngleField(1.0), AngleField(2.0), std::vector<std::uint16_t>(129));
  Bytes stream = lsn0;
  stream.insert(stream.end(), check_bit.begin(), check_bit.end());
  stream.insert(stream.end(), too_long.begin(), too_long.end());
  const Bytes good = SpecExamplePacket();
  stream.insert(stream.end(), good.begin(), good.end());
  parser.Feed(stream, 0, &packets);
  parser.Flush(&packets);
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_EQ(parser.counters().bad_packets, 3u);
  EXPECT_EQ(parser.counters().skipped_bytes, lsn0.size() + check_bit.size() + too_long.size());
}

TEST(X4PacketParser, RandomBytesNeverStallOrGrow) {
  std::mt19937_64 rng(7);
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  std::uint64_t fed = 0;
  for (int chunk = 0; chunk < 2000; ++chunk) {
    Bytes b(rng() % 700);
    for (auto& x : b) x = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0xAA : rng());  // many AAs
    if (!b.empty() && rng() % 3 == 0) b[rng() % b.size()] = 0x55;
    parser.Feed(b, chunk * 1000, &packets, &replies);
    fed += b.size();
    EXPECT_LE(parser.buffered_bytes(), kX4MaxPacketBytes);
  }
  EXPECT_EQ(parser.counters().bytes, fed);
  EXPECT_GT(parser.counters().resyncs, 0u);
  EXPECT_GT(parser.counters().skipped_bytes, fed * 9 / 10);
  // A good packet after all that is still found.
  const std::size_t before = packets.size();
  Bytes tail(kX4MaxPacketBytes, 0x00);  // flush any false header still buffered
  const Bytes good = SpecExamplePacket();
  tail.insert(tail.end(), good.begin(), good.end());
  parser.Feed(tail, 3'000'000, &packets);
  parser.Flush(&packets);
  ASSERT_EQ(packets.size(), before + 1);
  EXPECT_DOUBLE_EQ(packets.back().samples[0].range_m, 7.16125);
}

TEST(X4PacketParser, RepliesBetweenPackets) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  X4DeviceInfo info;
  info.firmware_major = 3;
  info.serial[15] = 9;
  Bytes stream;
  for (auto b : EncodeX4ReplyHeader(X4DeviceInfoReplyHeader())) stream.push_back(b);
  for (auto b : EncodeX4DeviceInfo(info)) stream.push_back(b);
  for (auto b : EncodeX4ReplyHeader(X4ScanReplyHeader())) stream.push_back(b);
  const Bytes good = SpecExamplePacket();
  stream.insert(stream.end(), good.begin(), good.end());
  parser.Feed(stream, 5000, &packets, &replies);
  parser.Flush(&packets);
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].header, X4DeviceInfoReplyHeader());
  EXPECT_EQ(DecodeX4DeviceInfo(replies[0].payload), info);
  EXPECT_EQ(replies[1].header.type, 0x81);
  EXPECT_TRUE(replies[1].payload.empty());
  EXPECT_EQ(packets.size(), 1u);
  EXPECT_EQ(parser.counters().replies, 2u);
  EXPECT_EQ(parser.counters().skipped_bytes, 0u);
}

TEST(X4PacketParser, ResetDropsThePartialPacket) {
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  const Bytes good = SpecExamplePacket();
  parser.Feed(std::span(good).first(50), 0, &packets);
  EXPECT_EQ(parser.buffered_bytes(), 50u);
  parser.Reset();
  EXPECT_EQ(parser.buffered_bytes(), 0u);
  parser.Feed(std::span(good).subspan(50), 1000, &packets);  // the rest alone is garbage
  parser.Feed(good, 2000, &packets);
  parser.Flush(&packets);
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_EQ(parser.counters().skipped_bytes, 40u);
}

TEST(X4ParserOptions, Validate) {
  EXPECT_TRUE(X4ParserOptions{}.Validate().ok());
  X4ParserOptions o;
  o.baud_rate = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_samples_per_packet = 256;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.sample_rate_hz = NAN;
  EXPECT_FALSE(o.Validate().ok());
}

// ---- Assembler ----

// One revolution of packets: a zero packet at `zero_deg`, then point-cloud packets of `per`
// samples stepping `step_deg`, `n` samples in all (zero sample included), times `t0` + 200 us i.
std::vector<X4Packet> Revolution(double zero_deg, double step_deg, int n, int per, core::TimeUs t0,
                                 double range_m = 2.0) {
  std::vector<X4Packet> out;
  int i = 0;
  while (i < n) {
    X4Packet p;
    p.start_of_revolution = i == 0;
    const int count = i == 0 ? 1 : std::min(per, n - i);
    for (int k = 0; k < count; ++k, ++i) {
      X4Sample s;
      s.raw_angle_deg = WrapX4Degrees(zero_deg + i * step_deg);
      s.device_angle_deg = s.raw_angle_deg;
      s.range_m = range_m;
      s.time_us = t0 + 200 * i;
      p.samples.push_back(s);
    }
    out.push_back(p);
  }
  return out;
}

TEST(X4ScanAssembler, WholeRevolutionsBetweenZeroPackets) {
  X4ScanAssembler assembler;
  std::vector<X4Scan> scans;
  const double step = 360.0 / 714.0;
  for (int r = 0; r < 3; ++r) {
    for (const auto& p : Revolution(0.0, step, 714, 40, r * 714 * 200)) {
      assembler.AddPacket(p, &scans);
    }
  }
  ASSERT_EQ(scans.size(), 2u);  // the third ends only at the next zero packet
  for (const X4Scan& s : scans) {
    EXPECT_TRUE(s.complete);
    EXPECT_TRUE(s.started_at_zero && s.ended_at_zero);
    EXPECT_EQ(s.samples.size(), 714u);
    EXPECT_NEAR(s.scan_frequency_hz, 1e6 / (714 * 200.0), 1e-9);
    EXPECT_EQ(s.start_time_us, s.samples.front().time_us);
    EXPECT_EQ(s.end_time_us - s.start_time_us, 713 * 200);
  }
  EXPECT_EQ(scans[1].sequence, 1u);
  EXPECT_NEAR(assembler.last_scan_frequency_hz(), 7.0028, 1e-3);
  assembler.Flush(&scans);
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_FALSE(scans[2].complete);
  EXPECT_FALSE(scans[2].ended_at_zero);
  EXPECT_EQ(scans[2].scan_frequency_hz, 0.0);
}

TEST(X4ScanAssembler, ClockwiseDegreesBecomeCounterClockwiseRadians) {
  X4ScanAssemblerOptions o;
  X4ScanAssembler plain(o);
  o.mount_yaw_rad = kPi / 2;  // the X4's 0 deg points left
  X4ScanAssembler turned(o);
  X4Packet zero;
  zero.start_of_revolution = true;
  const double device_deg[] = {0.0, 90.0, 135.0, 300.0, 350.0};
  for (int i = 0; i < 5; ++i) {
    X4Sample s;
    s.raw_angle_deg = s.device_angle_deg = device_deg[i];
    s.time_us = i;
    zero.samples.push_back(s);
  }
  std::vector<X4Scan> a, b;
  plain.AddPacket(zero, &a);
  turned.AddPacket(zero, &b);
  plain.Flush(&a);
  turned.Flush(&b);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  // 90 deg clockwise is the robot's right: -pi/2; 300 deg clockwise is 60 deg to the left.
  const double expected_plain[] = {0.0, -kPi / 2, -3 * kPi / 4, kPi / 3, kPi / 18};
  const double expected_turned[] = {kPi / 2, 0.0, -kPi / 4, 5 * kPi / 6, kPi / 2 + kPi / 18};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(a[0].samples[i].angle_rad, expected_plain[i], 1e-12) << i;
    EXPECT_NEAR(b[0].samples[i].angle_rad, expected_turned[i], 1e-12) << i;
  }
}

TEST(X4ScanAssembler, FlagsLostPacketsAndPartialStarts) {
  X4ScanAssembler assembler;
  std::vector<X4Scan> scans;
  const double step = 360.0 / 714.0;
  auto rev0 = Revolution(0.0, step, 714, 40, 0);
  // Join mid-revolution: drop the zero packet and the first 5 packets of the first revolution.
  for (std::size_t i = 6; i < rev0.size(); ++i) assembler.AddPacket(rev0[i], &scans);
  auto rev1 = Revolution(0.0, step, 714, 40, 714 * 200);
  for (std::size_t i = 0; i < rev1.size(); ++i) {
    if (i != 9) assembler.AddPacket(rev1[i], &scans);  // packet 9 lost
  }
  for (const auto& p : Revolution(0.0, step, 714, 40, 2 * 714 * 200)) {
    assembler.AddPacket(p, &scans);
  }
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_FALSE(scans[0].started_at_zero);
  EXPECT_TRUE(scans[0].ended_at_zero);
  EXPECT_FALSE(scans[0].complete);
  EXPECT_TRUE(scans[1].started_at_zero);
  EXPECT_EQ(scans[1].gaps, 1);
  EXPECT_FALSE(scans[1].complete);
  EXPECT_EQ(scans[1].samples.size(), 714u - 40u);
  EXPECT_EQ(assembler.counters().gaps, 1u);

  X4ScanAssemblerOptions o;
  o.emit_partial_scans = false;
  X4ScanAssembler strict(o);
  std::vector<X4Scan> strict_scans;
  for (std::size_t i = 6; i < rev0.size(); ++i) strict.AddPacket(rev0[i], &strict_scans);
  for (const auto& p : rev1) strict.AddPacket(p, &strict_scans);
  EXPECT_TRUE(strict_scans.empty());
  EXPECT_EQ(strict.counters().dropped_partial, 1u);
}

TEST(X4ScanAssembler, LostZeroPacketSplitsAtAFullTurn) {
  X4ScanAssembler assembler;
  std::vector<X4Scan> scans;
  const double step = 360.0 / 714.0;
  for (int r = 0; r < 4; ++r) {
    auto rev = Revolution(348.640625, step, 714, 40, r * 714 * 200);
    for (std::size_t i = 0; i < rev.size(); ++i) {
      if (r == 1 && i == 0) continue;  // the second revolution's zero packet is lost
      assembler.AddPacket(rev[i], &scans);
    }
  }
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_EQ(assembler.counters().missing_zero, 1u);
  // The first scan ran a bit past its turn (the margin) before it was cut: none is complete
  // until the third revolution, which begins and ends at zero packets.
  EXPECT_FALSE(scans[0].complete);
  EXPECT_FALSE(scans[0].ended_at_zero);
  EXPECT_LE(scans[0].samples.size(), 714u + 6u);
  EXPECT_FALSE(scans[1].started_at_zero);
  EXPECT_TRUE(scans[2].complete);
  EXPECT_EQ(scans[2].samples.size(), 714u);
}

TEST(X4ScanAssembler, OverflowAndTimeGapEndScans) {
  X4ScanAssemblerOptions o;
  o.max_samples_per_scan = 100;
  X4ScanAssembler assembler(o);
  std::vector<X4Scan> scans;
  const auto rev = Revolution(0.0, 360.0 / 714.0, 714, 40, 0);
  for (const auto& p : rev) assembler.AddPacket(p, &scans);
  EXPECT_EQ(scans.size(), 7u);
  for (const X4Scan& s : scans) EXPECT_LE(s.samples.size(), 100u);
  EXPECT_EQ(assembler.counters().overflows, 7u);

  X4ScanAssembler gaps;
  std::vector<X4Scan> gap_scans;
  auto late = Revolution(0.0, 360.0 / 714.0, 714, 40, 0);
  for (std::size_t i = 0; i < late.size(); ++i) {
    if (i >= 5) {
      for (auto& s : late[i].samples) s.time_us += 1'000'000;  // the motor stopped for 1 s
    }
    gaps.AddPacket(late[i], &gap_scans);
  }
  ASSERT_EQ(gap_scans.size(), 1u);
  EXPECT_FALSE(gap_scans[0].complete);
  EXPECT_EQ(gaps.counters().time_gaps, 1u);
}

TEST(X4ScanAssemblerOptions, Validate) {
  EXPECT_TRUE(X4ScanAssemblerOptions{}.Validate().ok());
  X4ScanAssemblerOptions o;
  o.max_gap_deg = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_samples_per_scan = 1;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.mount_yaw_rad = NAN;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::drivers
