#include "autopilot/drivers/link.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>

#include "autopilot/drivers/link_decode.hpp"

namespace autopilot::drivers {
namespace {

link::Telemetry SampleTelemetry() {
  link::Telemetry t{};
  t.time_us = 0x01020304u;
  t.state = link::kArmed;
  t.faults = link::kFaultIrLeft;
  t.last_command_seq = 513;
  t.accel_raw[0] = 0;  // zeros in the body exercise COBS
  t.accel_raw[1] = -120;
  t.accel_raw[2] = 8192;
  t.gyro_raw[2] = -655;
  t.mag_raw[0] = 300;
  t.ir_mm[1] = 250;
  t.battery_main_mv = 24'600;
  t.motor_duty_permille = -400;
  return t;
}

std::vector<std::uint8_t> Concat(std::initializer_list<std::vector<std::uint8_t>> parts) {
  std::vector<std::uint8_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

TEST(CobsTest, RoundTripsZerosAndLongRuns) {
  std::mt19937 rng(3);
  for (std::size_t n : {1u, 2u, 253u, 254u, 255u, 600u}) {
    std::vector<std::uint8_t> in(n);
    for (auto& b : in) b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0 : rng() % 256);
    if (n == 600) std::fill(in.begin(), in.begin() + 300, 7);  // a run longer than 254
    std::vector<std::uint8_t> enc(n + n / 254 + 2);
    const std::size_t m = link::CobsEncode(in.data(), n, enc.data());
    for (std::size_t i = 0; i < m; ++i) ASSERT_NE(enc[i], 0) << "n=" << n;
    std::vector<std::uint8_t> dec(n);
    ASSERT_EQ(link::CobsDecode(enc.data(), m, dec.data(), n), n);
    EXPECT_EQ(dec, in);
  }
  const std::uint8_t bad[] = {5, 1, 2};  // code points past the end
  std::uint8_t out[8];
  EXPECT_EQ(link::CobsDecode(bad, 3, out, sizeof(out)), 0u);
}

TEST(LinkTest, Crc16IsCcittFalse) {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(link::Crc16(check, sizeof(check)), 0x29B1);  // the catalogue's check value
}

TEST(LinkTest, EveryMessageRoundTrips) {
  LinkDecoder d;
  std::vector<LinkMessage> out;
  const link::Telemetry t = SampleTelemetry();
  const link::DriveCommand c{-1500, 300, link::kDriveArm};
  const link::Hello h{link::kProtocolVersion, 0, 3, 1, 0x08};
  const link::SetCalibration cal{2048, 2400, 1700, 450, -450};
  const link::SetConfig cfg{200, 120};
  const link::ClearLatch cl{link::kFaultBump};
  const auto bytes =
      Concat({EncodeLinkFrame(t, 1), EncodeLinkFrame(c, 2), EncodeLinkFrame(h, 3),
              EncodeLinkFrame(cal, 4), EncodeLinkFrame(cfg, 5), EncodeLinkFrame(cl, 6)});
  d.Feed(bytes, 77, &out);
  ASSERT_EQ(out.size(), 6u);
  const auto& t2 = std::get<link::Telemetry>(out[0].payload);
  EXPECT_EQ(t2.time_us, t.time_us);
  EXPECT_EQ(t2.accel_raw[1], -120);
  EXPECT_EQ(t2.accel_raw[2], 8192);
  EXPECT_EQ(t2.gyro_raw[2], -655);
  EXPECT_EQ(t2.battery_main_mv, 24'600);
  EXPECT_EQ(t2.motor_duty_permille, -400);
  EXPECT_EQ(out[0].receive_time_us, 77);
  const auto& c2 = std::get<link::DriveCommand>(out[1].payload);
  EXPECT_EQ(c2.speed_mmps, -1500);
  EXPECT_EQ(c2.steering_mrad, 300);
  EXPECT_EQ(std::get<link::Hello>(out[2].payload).reset_cause, 0x08);
  EXPECT_EQ(std::get<link::SetCalibration>(out[3].payload).steering_right_mrad, -450);
  EXPECT_EQ(std::get<link::SetConfig>(out[4].payload).failsafe_timeout_ms, 200);
  EXPECT_EQ(std::get<link::ClearLatch>(out[5].payload).faults, link::kFaultBump);
  EXPECT_EQ(out[5].seq, 6);
  EXPECT_EQ(d.counters().frames, 6);
  EXPECT_EQ(d.counters().seq_gaps, 0);
  EXPECT_EQ(d.counters().skipped_bytes, 0);
}

TEST(LinkTest, AFrameSplitAcrossChunksAtEveryByteDecodes) {
  const auto frame = EncodeLinkFrame(SampleTelemetry(), 9);
  for (std::size_t cut = 0; cut <= frame.size(); ++cut) {
    LinkDecoder d;
    std::vector<LinkMessage> out;
    d.Feed(std::span(frame).first(cut), 1, &out);
    d.Feed(std::span(frame).subspan(cut), 2, &out);
    ASSERT_EQ(out.size(), 1u) << "cut at " << cut;
    EXPECT_EQ(out[0].receive_time_us, cut == frame.size() ? 1 : 2);
  }
}

TEST(LinkTest, DamageIsCountedAndTheNextFrameDecodes) {
  const auto good = EncodeLinkFrame(SampleTelemetry(), 10);
  auto flipped = EncodeLinkFrame(SampleTelemetry(), 11);
  flipped[5] ^= 0x10;
  auto truncated = EncodeLinkFrame(SampleTelemetry(), 12);
  truncated.erase(truncated.begin() + 10, truncated.end() - 1);  // cut, keeps the delimiter
  const link::DriveCommand c{1, 2, 0};
  auto wrong_version = std::vector<std::uint8_t>(link::kMaxFrame);
  {
    // Build a frame by hand with version 9.
    std::uint8_t payload[16];
    link::Writer w(payload, sizeof(payload));
    w.U8(9);
    w.U8(link::kDriveCommand);
    w.U16(13);
    c.Encode(w);
    std::size_t n = w.size();
    const std::uint16_t crc = link::Crc16(payload, n);
    payload[n++] = static_cast<std::uint8_t>(crc & 0xff);
    payload[n++] = static_cast<std::uint8_t>(crc >> 8);
    wrong_version.resize(link::CobsEncode(payload, n, wrong_version.data()));
    wrong_version.push_back(0);
  }
  std::vector<std::uint8_t> garbage_no_zero(500, 0x55);
  garbage_no_zero.push_back(0);
  const auto bytes = Concat({flipped, truncated, wrong_version, garbage_no_zero, good});
  LinkDecoder d;
  std::vector<LinkMessage> out;
  d.Feed(bytes, 0, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].seq, 10);
  const LinkCounters& k = d.counters();
  EXPECT_EQ(k.bad_crc, 1);
  EXPECT_EQ(k.bad_cobs + k.bad_crc + k.bad_length, 2);  // the truncated one fails one of them
  EXPECT_EQ(k.bad_version, 1);
  EXPECT_EQ(k.oversize, 1);
  EXPECT_GT(k.skipped_bytes, 500);
}

TEST(LinkTest, SequenceGapsAreCountedAndRestartsAreNot) {
  LinkDecoder d;
  std::vector<LinkMessage> out;
  const auto t = SampleTelemetry();
  d.Feed(Concat({EncodeLinkFrame(t, 100), EncodeLinkFrame(t, 101), EncodeLinkFrame(t, 104)}), 0,
         &out);
  EXPECT_EQ(d.counters().seq_gaps, 2);
  d.Feed(EncodeLinkFrame(t, 0), 0, &out);  // the firmware rebooted
  EXPECT_EQ(d.counters().seq_gaps, 2);
  EXPECT_EQ(out.size(), 4u);
}

TEST(LinkTest, RandomBytesNeverCrashAndGoodFramesStillDecode) {
  std::mt19937 rng(11);
  LinkDecoder d;
  std::vector<LinkMessage> out;
  std::int64_t sent = 0;
  for (int round = 0; round < 200; ++round) {
    std::vector<std::uint8_t> noise(rng() % 100);
    for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
    d.Feed(noise, round, &out);
    // A delimiter ends whatever the noise left, then a good frame.
    const auto frame =
        Concat({{0}, EncodeLinkFrame(SampleTelemetry(), static_cast<std::uint16_t>(round))});
    d.Feed(frame, round, &out);
    ++sent;
  }
  std::int64_t good = 0;
  for (const auto& m : out) good += std::holds_alternative<link::Telemetry>(m.payload) ? 1 : 0;
  EXPECT_GE(good, sent);  // noise can, very rarely, hold a valid frame too
}

}  // namespace
}  // namespace autopilot::drivers

namespace autopilot::drivers {
namespace {

// The seed corpus was written by an independent encoder (a few lines of Python following the
// header's description): the C++ decoder must agree with it.
TEST(LinkTest, DecodesFramesWrittenByAnIndependentEncoder) {
  std::ifstream in(
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/drivers/link/corpus/telemetry_stream",
      std::ios::binary);
  ASSERT_TRUE(in);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  LinkDecoder d;
  std::vector<LinkMessage> out;
  d.Feed(bytes, 0, &out);
  ASSERT_EQ(out.size(), 5u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& t = std::get<link::Telemetry>(out[i].payload);
    EXPECT_EQ(out[i].seq, i);
    EXPECT_EQ(t.time_us, 123456u);
    EXPECT_EQ(t.state, link::kArmed);
    EXPECT_EQ(t.accel_raw[2], 8192);
    EXPECT_EQ(t.gyro_raw[2], -655);
    EXPECT_EQ(t.ir_mm[1], 250);
    EXPECT_EQ(t.battery_main_mv, 24600);
    EXPECT_EQ(t.motor_duty_permille, -400);
    EXPECT_EQ(t.loop_time_max_us, 900);
  }
  EXPECT_EQ(d.counters().skipped_bytes, 0);
}

}  // namespace
}  // namespace autopilot::drivers

namespace autopilot::drivers {
namespace {

TEST(DecodeLinkTest, PrintsAJsonLinePerFrameAndTheCounters) {
  std::string bytes;
  for (const auto& f :
       {EncodeLinkFrame(link::Hello{1, 0, 1, 0, 1}, 0), EncodeLinkFrame(SampleTelemetry(), 1),
        std::vector<std::uint8_t>{0x42, 0x42, 0x00}, EncodeLinkFrame(SampleTelemetry(), 3)}) {
    bytes.append(f.begin(), f.end());
  }
  std::istringstream in(bytes);
  std::ostringstream out;
  EXPECT_EQ(DecodeLink(in, out), 0);
  const std::string text = out.str();
  EXPECT_NE(
      text.find("{\"seq\":0,\"type\":\"hello\",\"protocol_version\":1,\"firmware\":\"0.1.0\""),
      std::string::npos)
      << text;
  EXPECT_NE(text.find("\"type\":\"telemetry\",\"time_us\":16909060,\"state\":\"armed\""),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\"accel_raw\":[0,-120,8192]"), std::string::npos) << text;
  EXPECT_NE(text.find("frames=3 bad_crc=0 bad_cobs=1 bad_length=0 bad_version=0 unknown_type=0 "
                      "oversize=0 seq_gaps=1"),
            std::string::npos)
      << text;
}

}  // namespace
}  // namespace autopilot::drivers
