// The simulator's X4 bytes through the real parser and assembler give back the emitter's ground
// truth: ranges within the modelled noise, angles within the quantisation, times at 5 kHz / 7 Hz.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"

namespace autopilot::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = kPi / 180.0;

double AngleDiffRad(double a, double b) {
  double d = std::fmod(a - b, 2.0 * kPi);
  if (d > kPi) d -= 2.0 * kPi;
  if (d < -kPi) d += 2.0 * kPi;
  return d;
}

// A room seen from (0.7, -0.4): walls at x = -3 and 4, y = -2 and 2.5; an open door (nothing
// within range), a far corridor (12 m: beyond 10 m) and a cable right at the sensor (0.08 m).
double Room(double angle_rad) {
  if (angle_rad > 1.0 && angle_rad < 1.3) return kInf;
  if (angle_rad > 2.5 && angle_rad < 2.7) return 12.0;
  if (angle_rad > -2.0 && angle_rad < -1.9) return 0.08;
  const double px = 0.7, py = -0.4, c = std::cos(angle_rad), s = std::sin(angle_rad);
  double t = kInf;
  if (c > 1e-12) t = std::min(t, (4.0 - px) / c);
  if (c < -1e-12) t = std::min(t, (-3.0 - px) / c);
  if (s > 1e-12) t = std::min(t, (2.5 - py) / s);
  if (s < -1e-12) t = std::min(t, (-2.0 - py) / s);
  return t;
}

struct SimRun {
  std::vector<X4Chunk> chunks;
  std::vector<X4TruthSample> truth;
  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  std::vector<X4Scan> scans;
  X4ParserCounters counters;
};

std::vector<X4Chunk> Start(X4Emitter* emitter, core::TimeUs t_us) {
  std::vector<X4Chunk> out;
  const auto cmd = EncodeX4Command(X4Command::kStartScan);
  emitter->OnHostBytes(cmd, t_us, &out);
  return out;
}

SimRun Simulate(const X4EmitterOptions& eo, double seconds, const X4RangeFunction& world,
                const X4ScanAssemblerOptions& ao = {}) {
  SimRun run;
  X4Emitter emitter(eo);
  run.chunks = Start(&emitter, 1'000'000);
  // The simulator steps the sensor at 100 Hz.
  for (core::TimeUs t = 1'000'000; t <= 1'000'000 + core::FromSeconds(seconds); t += 10'000) {
    emitter.Advance(t, world, &run.chunks, &run.truth);
  }
  X4PacketParser parser;
  X4ScanAssembler assembler(ao);
  for (const X4Chunk& c : run.chunks) parser.Feed(c.bytes, c.time_us, &run.packets, &run.replies);
  parser.Flush(&run.packets);
  for (const X4Packet& p : run.packets) assembler.AddPacket(p, &run.scans);
  assembler.Flush(&run.scans);
  run.counters = parser.counters();
  return run;
}

std::vector<X4ScanSample> AllScanSamples(const SimRun& run) {
  std::vector<X4ScanSample> out;
  for (const X4Scan& s : run.scans) out.insert(out.end(), s.samples.begin(), s.samples.end());
  return out;
}

TEST(X4RoundTrip, NoiseFreeGivesTruthWithinQuantisation) {
  X4EmitterOptions eo;
  eo.range_sigma_floor_m = 0.0;
  eo.range_sigma_fraction = 0.0;
  const SimRun run = Simulate(eo, 1.0, Room);
  ASSERT_EQ(run.replies.size(), 1u);
  EXPECT_EQ(run.replies[0].header, X4ScanReplyHeader());
  EXPECT_EQ(run.counters.skipped_bytes, 0u);
  EXPECT_EQ(run.counters.bad_checksum, 0u);
  const auto samples = AllScanSamples(run);
  // The truth also holds the samples of the packet still being filled when the run ends.
  ASSERT_LE(samples.size(), run.truth.size());
  ASSERT_LT(run.truth.size() - samples.size(), 40u);
  ASSERT_GT(samples.size(), 4900u);  // 5 kHz for 1 s

  // FSA and LSA are rounded to 1/64 deg; interpolation keeps the error within half of that.
  const double angle_tol_rad = (0.5 / 64.0 + 1e-3) * kDegToRad;
  int no_return = 0, returns = 0;
  double max_angle_err = 0.0, max_range_err = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const X4TruthSample& t = run.truth[i];
    const X4ScanSample& s = samples[i];
    EXPECT_NEAR(static_cast<double>(s.time_us), static_cast<double>(t.time_us), 1.0) << i;
    EXPECT_EQ(s.range_m, t.measured_range_m) << i;
    const bool in_range =
        std::isfinite(t.true_range_m) && t.true_range_m >= 0.12 && t.true_range_m <= 10.0;
    if (in_range) {
      ++returns;
      max_range_err = std::max(max_range_err, std::abs(s.range_m - t.true_range_m));
    } else {
      ++no_return;
      EXPECT_EQ(s.range_m, 0.0) << i;
    }
    max_angle_err = std::max(max_angle_err, std::abs(AngleDiffRad(s.angle_rad, t.angle_rad)));
  }
  EXPECT_LE(max_range_err, 0.125e-3 + 1e-9);  // quarter-millimetre steps
  EXPECT_LE(max_angle_err, angle_tol_rad);
  // The door (0.3 rad), the corridor (0.2 rad) and the cable (0.1 rad) give no return.
  EXPECT_NEAR(no_return / static_cast<double>(samples.size()), 0.6 / (2 * kPi), 0.01);
  EXPECT_GT(returns, 4000);
  std::printf("noise-free: %zu samples, max angle error %.5f deg, max range error %.4f mm\n",
              samples.size(), max_angle_err / kDegToRad, max_range_err * 1e3);
}

TEST(X4RoundTrip, TimesAndFrequencyAt7HzAnd5kHz) {
  const SimRun run = Simulate({}, 1.5, Room);
  const auto samples = AllScanSamples(run);
  ASSERT_FALSE(samples.empty());
  for (std::size_t i = 1; i < samples.size(); ++i) {
    const core::DurationUs dt = samples[i].time_us - samples[i - 1].time_us;
    ASSERT_GE(dt, 199) << i;
    ASSERT_LE(dt, 201) << i;
  }
  int complete = 0;
  double sum_hz = 0.0;
  for (const X4Scan& s : run.scans) {
    if (!s.complete) continue;
    ++complete;
    // 5000 / 7 = 714.3 samples a revolution.
    EXPECT_TRUE(s.samples.size() == 714u || s.samples.size() == 715u) << s.samples.size();
    EXPECT_NEAR(s.scan_frequency_hz, 7.0, 0.02);
    EXPECT_NEAR(static_cast<double>(s.end_time_us - s.start_time_us),
                static_cast<double>(s.samples.size() - 1) * 200.0, 2.0);
    sum_hz += s.scan_frequency_hz;
  }
  // Every scan but the last (cut by the end of the run) is whole: 1.5 s at 7 Hz.
  EXPECT_EQ(complete, 10);
  EXPECT_EQ(run.scans.size(), 11u);
  EXPECT_FALSE(run.scans.back().complete);
  EXPECT_NEAR(sum_hz / complete, 7.0, 0.003);
  std::printf("scans %zu, mean scan frequency %.4f Hz\n", run.scans.size(), sum_hz / complete);
}

TEST(X4RoundTrip, RangesWithinTheModelledNoise) {
  X4EmitterOptions eo;
  eo.seed = 42;
  const auto ring = [](double) { return 3.0; };
  const SimRun run = Simulate(eo, 1.0, ring);
  const auto samples = AllScanSamples(run);
  // The truth also holds the samples of the packet still being filled when the run ends.
  ASSERT_LE(samples.size(), run.truth.size());
  ASSERT_LT(run.truth.size() - samples.size(), 40u);
  const double sigma_m = std::max(eo.range_sigma_floor_m, eo.range_sigma_fraction * 3.0);
  double sum = 0.0, sum2 = 0.0, max_angle_err = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double err = samples[i].range_m - 3.0;
    EXPECT_LT(std::abs(err), 5.0 * sigma_m) << i;
    sum += err;
    sum2 += err * err;
    // The correction of the noisy range moves the angle a little beyond the quantisation.
    const double corr_shift_deg =
        std::abs(X4AngleCorrectionDeg(samples[i].range_m * 1e3) - X4AngleCorrectionDeg(3000.0));
    max_angle_err = std::max(max_angle_err,
                             std::abs(AngleDiffRad(samples[i].angle_rad, run.truth[i].angle_rad)) -
                                 corr_shift_deg * kDegToRad);
  }
  const double n = static_cast<double>(samples.size());
  const double mean = sum / n, stddev = std::sqrt(sum2 / n - mean * mean);
  EXPECT_LT(std::abs(mean), 4.0 * sigma_m / std::sqrt(n));
  EXPECT_NEAR(stddev, sigma_m, 0.06 * sigma_m);
  EXPECT_LE(max_angle_err, (0.5 / 64.0 + 1e-3) * kDegToRad);
  std::printf("3 m ring: %zu samples, bias %.3f mm, stddev %.3f mm (model %.3f mm)\n",
              samples.size(), mean * 1e3, stddev * 1e3, sigma_m * 1e3);
}

TEST(X4RoundTrip, DropoutsAndMountYaw) {
  X4EmitterOptions eo;
  eo.dropout_probability = 0.1;
  eo.mount_yaw_rad = kPi / 2;
  eo.zero_angle_deg = 22313.0 / 64.0;  // the spec example's zero packet angle
  eo.report_frequency_in_ct = true;
  X4ScanAssemblerOptions ao;
  ao.mount_yaw_rad = kPi / 2;
  const SimRun run = Simulate(eo, 1.0, Room, ao);
  const auto samples = AllScanSamples(run);
  // The truth also holds the samples of the packet still being filled when the run ends.
  ASSERT_LE(samples.size(), run.truth.size());
  ASSERT_LT(run.truth.size() - samples.size(), 40u);
  int dropped = 0, returns = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(samples[i].range_m, run.truth[i].measured_range_m);
    EXPECT_LE(std::abs(AngleDiffRad(samples[i].angle_rad, run.truth[i].angle_rad)),
              0.05 * kDegToRad);
    const double r = run.truth[i].true_range_m;
    if (std::isfinite(r) && r >= 0.12 && r <= 10.0) {
      ++returns;
      if (samples[i].range_m == 0.0) ++dropped;
    }
  }
  EXPECT_NEAR(dropped / static_cast<double>(returns), 0.1, 0.015);
  int complete = 0;
  for (const X4Scan& s : run.scans) {
    if (!s.complete) continue;
    ++complete;
    EXPECT_DOUBLE_EQ(s.device_frequency_hz, 7.0);
  }
  EXPECT_GE(complete, 6);
}

TEST(X4RoundTrip, ChunkedReadsGiveTheSameSamples) {
  X4EmitterOptions whole;
  X4EmitterOptions pieces;
  pieces.max_chunk_bytes = 7;
  const SimRun a = Simulate(whole, 0.5, Room);
  const SimRun b = Simulate(pieces, 0.5, Room);
  ASSERT_GT(b.chunks.size(), 5 * a.chunks.size());
  ASSERT_EQ(a.packets.size(), b.packets.size());
  for (std::size_t i = 0; i < a.packets.size(); ++i) {
    ASSERT_EQ(a.packets[i].samples.size(), b.packets[i].samples.size());
    for (std::size_t k = 0; k < a.packets[i].samples.size(); ++k) {
      EXPECT_EQ(a.packets[i].samples[k].range_m, b.packets[i].samples[k].range_m);
      EXPECT_NEAR(static_cast<double>(a.packets[i].samples[k].time_us),
                  static_cast<double>(b.packets[i].samples[k].time_us), 1.0);
    }
  }
}

TEST(X4RoundTrip, SameSeedSameBytes) {
  X4EmitterOptions eo;
  eo.seed = 5;
  const SimRun a = Simulate(eo, 0.3, Room);
  const SimRun b = Simulate(eo, 0.3, Room);
  eo.seed = 6;
  const SimRun c = Simulate(eo, 0.3, Room);
  ASSERT_EQ(a.chunks.size(), b.chunks.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.chunks.size(); ++i) {
    EXPECT_EQ(a.chunks[i].bytes, b.chunks[i].bytes);
    EXPECT_EQ(a.chunks[i].time_us, b.chunks[i].time_us);
    if (i < c.chunks.size() && a.chunks[i].bytes != c.chunks[i].bytes) differs = true;
  }
  EXPECT_TRUE(differs);
}

TEST(X4RoundTrip, LineTimingIs128000Baud) {
  X4Emitter emitter;
  auto chunks = Start(&emitter, 0);
  emitter.Advance(200'000, Room, &chunks);
  ASSERT_GT(chunks.size(), 10u);
  std::uint64_t bytes = 0;
  for (std::size_t i = 1; i < chunks.size(); ++i) {
    EXPECT_GT(chunks[i].time_us, chunks[i - 1].time_us);
    // No two chunks overlap on the line: each needs 78.125 us a byte after the previous one.
    EXPECT_GE(static_cast<double>(chunks[i].time_us - chunks[i - 1].time_us),
              static_cast<double>(chunks[i].bytes.size()) * 78.125 - 1.0);
    bytes += chunks[i].bytes.size();
  }
  // 5000 samples/s * 2 bytes + headers: below the line's 12800 bytes/s.
  const double rate =
      static_cast<double>(bytes) / core::ToSeconds(chunks.back().time_us - chunks.front().time_us);
  EXPECT_GT(rate, 10'000.0);
  EXPECT_LT(rate, 12'800.0);
}

TEST(X4RoundTrip, CommandsAndReplies) {
  X4EmitterOptions eo;
  eo.device_info.firmware_major = 2;
  eo.device_info.serial[0] = 0xA;
  eo.health.status = X4Health::kWarning;
  eo.health.error_code = 0x0102;
  X4Emitter emitter(eo);
  X4PacketParser parser;
  std::vector<X4Chunk> chunks;
  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  const auto send = [&](X4Command c, core::TimeUs t) {
    emitter.OnHostBytes(EncodeX4Command(c), t, &chunks);
  };
  send(X4Command::kDeviceInfo, 1000);
  send(X4Command::kHealth, 100'000);
  send(X4Command::kHealthSdk, 200'000);
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0].bytes.size(), 27u);
  EXPECT_EQ(chunks[0].time_us, 1000 + 1000 + std::llround(27 * 78.125));
  for (const X4Chunk& c : chunks) parser.Feed(c.bytes, c.time_us, &packets, &replies);
  ASSERT_EQ(replies.size(), 3u);
  EXPECT_EQ(DecodeX4DeviceInfo(replies[0].payload), eo.device_info);
  EXPECT_EQ(DecodeX4Health(replies[1].payload), eo.health);
  EXPECT_EQ(DecodeX4Health(replies[2].payload), eo.health);
  EXPECT_EQ(replies[0].time_us, chunks[0].time_us);

  chunks.clear();
  send(X4Command::kStartScan, 300'000);
  EXPECT_TRUE(emitter.scanning());
  send(X4Command::kDeviceInfo, 300'100);  // ignored while scanning
  EXPECT_EQ(emitter.ignored_commands(), 1u);
  emitter.Advance(500'000, Room, &chunks);
  send(X4Command::kStop, 500'000);
  EXPECT_FALSE(emitter.scanning());
  const std::size_t n = chunks.size();
  emitter.Advance(900'000, Room, &chunks);
  EXPECT_EQ(chunks.size(), n);  // silent after stop
  for (const X4Chunk& c : chunks) parser.Feed(c.bytes, c.time_us, &packets, &replies);
  ASSERT_EQ(replies.size(), 4u);
  EXPECT_EQ(replies[3].header, X4ScanReplyHeader());
  EXPECT_GT(packets.size(), 20u);
  EXPECT_TRUE(packets[0].start_of_revolution);
  EXPECT_EQ(parser.counters().skipped_bytes, 0u);

  // Noise on the host line is ignored; A5 A5 60 still starts.
  const std::uint8_t noise[] = {0x00, 0x60, 0xA5, 0xA5, 0x60};
  emitter.OnHostBytes(noise, 1'000'000, &chunks);
  EXPECT_TRUE(emitter.scanning());
}

// Flipped bytes, cut packets and garbage between packets: every intact packet comes back, every
// revolution whose packets (and both zero packets) are intact is a complete scan with true data.
TEST(X4RoundTrip, DamagedStreamRecoversAtTheNextGoodPacket) {
  X4EmitterOptions eo;
  eo.range_sigma_floor_m = 0.0;
  eo.range_sigma_fraction = 0.0;
  X4Emitter emitter(eo);
  std::vector<X4Chunk> chunks = Start(&emitter, 0);
  std::vector<X4TruthSample> truth;
  emitter.Advance(3'000'000, Room, &chunks, &truth);
  std::map<core::TimeUs, const X4TruthSample*> truth_by_time;
  for (const auto& t : truth) truth_by_time[t.time_us] = &t;

  std::mt19937_64 rng(11);
  X4PacketParser parser;
  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  std::vector<bool> revolution_damaged;  // indexed by revolution (zero packets seen so far)
  std::vector<bool> zero_damaged;
  int revolution = -1;
  std::size_t intact = 0;
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    X4Chunk c = chunks[i];
    if (i == 0) {  // the reply header
      parser.Feed(c.bytes, c.time_us, &packets, &replies);
      continue;
    }
    const bool zero = (c.bytes[2] & 1) != 0;
    if (zero) {
      ++revolution;
      revolution_damaged.push_back(false);
      zero_damaged.push_back(false);
    }
    const double u = std::uniform_real_distribution<double>(0, 1)(rng);
    bool damaged = false;
    if (u < 0.01) {  // flip one byte
      c.bytes[rng() % c.bytes.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
      damaged = true;
    } else if (u < 0.02) {  // cut
      c.bytes.resize(1 + rng() % (c.bytes.size() - 1));
      damaged = true;
    } else if (u < 0.04) {  // garbage right before the packet, in the same read
      std::vector<std::uint8_t> garbage(1 + rng() % 30);
      for (auto& g : garbage) g = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0xAA : rng());
      c.bytes.insert(c.bytes.begin(), garbage.begin(), garbage.end());
    }
    if (damaged) {
      if (revolution >= 0) revolution_damaged[static_cast<std::size_t>(revolution)] = true;
      if (zero) zero_damaged[static_cast<std::size_t>(revolution)] = true;
    } else {
      ++intact;
    }
    parser.Feed(c.bytes, c.time_us, &packets, &replies);
  }
  parser.Flush(&packets);
  EXPECT_EQ(packets.size(), intact);
  EXPECT_GT(parser.counters().bad_checksum + parser.counters().bad_packets, 0u);
  EXPECT_GT(parser.counters().resyncs, 10u);

  X4ScanAssembler assembler;
  std::vector<X4Scan> scans;
  for (const X4Packet& p : packets) assembler.AddPacket(p, &scans);
  // Revolution r is whole when it and the next zero packet are intact (the last one never ends).
  int expected_complete = 0;
  for (std::size_t r = 0; r + 1 < revolution_damaged.size(); ++r) {
    if (!revolution_damaged[r] && !zero_damaged[r + 1]) ++expected_complete;
  }
  int complete = 0;
  for (const X4Scan& s : scans) {
    if (!s.complete) continue;
    ++complete;
    EXPECT_NEAR(s.scan_frequency_hz, 7.0, 0.02);
    for (const X4ScanSample& x : s.samples) {
      const auto it = truth_by_time.lower_bound(x.time_us - 1);
      ASSERT_NE(it, truth_by_time.end());
      ASSERT_LE(std::abs(it->first - x.time_us), 1) << x.time_us;
      EXPECT_EQ(x.range_m, it->second->measured_range_m);
      EXPECT_LE(std::abs(AngleDiffRad(x.angle_rad, it->second->angle_rad)),
                (0.5 / 64.0 + 1e-3) * kDegToRad);
    }
  }
  EXPECT_EQ(complete, expected_complete);
  EXPECT_GT(complete, 5);
  std::printf("damaged stream: %zu chunks, %zu intact packets back, %d/%zu whole revolutions\n",
              chunks.size(), packets.size(), complete, revolution_damaged.size());
}

TEST(X4EmitterOptions, Validate) {
  EXPECT_TRUE(X4EmitterOptions{}.Validate().ok());
  X4EmitterOptions o;
  o.scan_frequency_hz = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_samples_per_packet = 2;  // 5 bytes of header per sample: more than the line carries
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.min_range_m = 11.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.range_sigma_fraction = NAN;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::drivers
