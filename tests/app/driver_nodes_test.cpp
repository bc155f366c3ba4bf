// The driver nodes driven through their channels on a virtual clock. lidar_driver: the X4's
// bytes in on LIDAR_RX (the simulator's YDLIDAR X4, answering what the driver writes on
// LIDAR_TX), revolutions out on SCAN and the counters on LIDAR_STATS. gnss_driver: a real
// NEO-M8N capture (tests/data/gnss_neo_m8n) in on GNSS_RX, one GNSS_FIX per epoch out, checked
// against gpsd's reference decode.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "byte_io.hpp"
#include "sensor_drivers.hpp"
#include "task_table.hpp"

namespace autopilot::app {
namespace {

class LidarNodeRig {
 public:
  LidarNodeRig() : registry_(clock_) {
    rx_ = &registry_.AddFifo<ByteChunk>(ChannelSpecOf(kLidarRx), 4096);
    tx_ = &registry_.AddFifo<ByteChunk>(ChannelSpecOf(kLidarTx), 64);
    scans_ = &registry_.AddLatest<autopilot::scan_t>(ChannelSpecOf(kScan),
                                                     telemetry::LcmEncoder<autopilot::scan_t>());
    stats_ = &registry_.AddLatest<autopilot::driver_stats_t>(
        ChannelSpecOf(kLidarStats), telemetry::LcmEncoder<autopilot::driver_stats_t>());
    io_ = std::make_unique<ChannelByteIo>(rx_, tx_);
    driver_ = std::make_unique<LidarDriver>(io_.get(), drivers::X4ParserOptions{},
                                            drivers::X4ScanAssemblerOptions{}, scans_, stats_);
  }

  // `seconds` of 10 ms steps: the device hears the driver's bytes and sends what it measured
  // (`range_m` everywhere, no return when `silent`), then the driver's task steps.
  void Run(double seconds, double range_m, bool silent = false) {
    const int steps = static_cast<int>(std::lround(seconds * 100.0));
    for (int i = 0; i < steps; ++i) {
      clock_.AdvanceTo(clock_.NowUs() + 10'000);
      const core::TimeUs now = clock_.NowUs();
      while (const auto m = tx_->Pop())
        x4_.OnHostBytes(m->payload.bytes, m->payload.time_us, &pending_);
      x4_.Advance(
          now, [&](double) { return range_m; }, &pending_);
      std::vector<drivers::X4Chunk> later;
      for (auto& c : pending_) {
        if (c.time_us > now) {
          later.push_back(std::move(c));
        } else if (!silent) {
          rx_->Publish(c.time_us, ByteChunk{c.time_us, std::move(c.bytes)});
        }
      }
      pending_ = std::move(later);
      core::TaskContext ctx;
      ctx.now_us = now;
      ctx.release_us = now;
      driver_->Step(ctx);
    }
  }

  const core::LatestChannel<autopilot::scan_t>* scans() const { return scans_; }
  const core::LatestChannel<autopilot::driver_stats_t>* stats() const { return stats_; }
  bool scanning() const { return x4_.scanning(); }
  std::uint64_t ignored_commands() const { return x4_.ignored_commands(); }

 private:
  core::VirtualClock clock_{0};
  core::ChannelRegistry registry_;
  core::FifoChannel<ByteChunk>* rx_ = nullptr;
  core::FifoChannel<ByteChunk>* tx_ = nullptr;
  core::LatestChannel<autopilot::scan_t>* scans_ = nullptr;
  core::LatestChannel<autopilot::driver_stats_t>* stats_ = nullptr;
  std::unique_ptr<ChannelByteIo> io_;
  std::unique_ptr<LidarDriver> driver_;
  drivers::X4Emitter x4_;
  std::vector<drivers::X4Chunk> pending_;
};

TEST(LidarDriverNodeTest, StartsTheScanAndPublishesEachRevolution) {
  LidarNodeRig rig;
  rig.Run(2.0, 3.0);
  EXPECT_TRUE(rig.scanning());  // the driver's start command reached the device
  const auto s = rig.scans()->Latest();
  ASSERT_TRUE(s);
  // 7 Hz for about two seconds: a dozen revolutions, each whole and about 5000 / 7 samples.
  EXPECT_GE(s->header.seq, 10);
  EXPECT_LE(s->header.seq, 14);
  EXPECT_TRUE(s->payload.complete);
  EXPECT_TRUE(s->header.valid);
  EXPECT_NEAR(s->payload.scan_frequency_hz, 7.0, 0.3);
  EXPECT_NEAR(s->payload.num_samples, 5000.0 / 7.0, 15.0);
  int near = 0;
  for (const float r : s->payload.range_m) near += std::abs(r - 3.0f) < 0.1f ? 1 : 0;
  EXPECT_GT(near, s->payload.num_samples * 9 / 10);
  // Its counters once a second.
  ASSERT_TRUE(rig.stats()->Latest());
  EXPECT_GT(rig.stats()->Latest()->payload.bytes, 10'000);
}

// A second of silence (a loose cable) makes the driver send the start command again; when the
// bytes come back, so do the revolutions.
TEST(LidarDriverNodeTest, AfterASilenceItAsksAgainAndScansAgain) {
  LidarNodeRig rig;
  rig.Run(1.0, 2.0);
  const std::int64_t before = rig.scans()->Latest()->header.seq;
  EXPECT_EQ(rig.ignored_commands(), 0u);
  rig.Run(1.5, 2.0, /*silent=*/true);                        // nothing arrives for 1.5 s
  EXPECT_LE(rig.scans()->Latest()->header.seq, before + 1);  // at most the held revolution
  // The repeated start reached the device (which, still scanning, ignores it, as the X4 does).
  EXPECT_GE(rig.ignored_commands(), 1u);
  rig.Run(1.0, 2.0);
  EXPECT_GE(rig.scans()->Latest()->header.seq, before + 5);  // scanning again
}

// The capture's epochs (each from its RMC on) arrive one a second on GNSS_RX; the driver steps
// at 100 Hz and publishes a fix per epoch, as gpsd decodes them.
TEST(GnssDriverNodeTest, OneFixPerEpochOfARealCapture) {
  std::ifstream in(std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/neo-m8n.log",
                   std::ios::binary);
  ASSERT_TRUE(in);
  std::vector<std::string> epochs;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    if (line.rfind("$GNRMC", 0) == 0 || epochs.empty()) epochs.emplace_back();
    epochs.back() += line + "\n";  // getline kept the CR: CR LF as sent
  }
  ASSERT_EQ(epochs.size(), 24u);  // 23 from an RMC on, and the capture's first lines before one
  core::VirtualClock clock(0);
  core::ChannelRegistry registry(clock);
  auto* rx = &registry.AddFifo<ByteChunk>(ChannelSpecOf(kGnssRx), 4096);
  auto* tx = &registry.AddFifo<ByteChunk>(ChannelSpecOf(kGnssTx), 64);
  auto* fixes = &registry.AddLatest<autopilot::gnss_fix_t>(
      ChannelSpecOf(kGnssFix), telemetry::LcmEncoder<autopilot::gnss_fix_t>());
  auto* stats = &registry.AddLatest<autopilot::driver_stats_t>(
      ChannelSpecOf(kGnssStats), telemetry::LcmEncoder<autopilot::driver_stats_t>());
  ChannelByteIo io(rx, tx);
  GnssDriver driver(&io, drivers::NmeaParserOptions{}, GeoOriginDeg{44.069, -121.3142, 1125.0},
                    fixes, stats);
  std::vector<autopilot::gnss_fix_t> published;
  std::int64_t seq = -1;
  for (int step = 0; step < 2500; ++step) {
    const core::TimeUs now = static_cast<core::TimeUs>(step) * 10'000;
    clock.AdvanceTo(now);
    if (step % 100 == 0 && static_cast<std::size_t>(step / 100) < epochs.size()) {
      const std::string& e = epochs[static_cast<std::size_t>(step / 100)];
      rx->Publish(now, ByteChunk{now, {e.begin(), e.end()}});
    }
    core::TaskContext ctx;
    ctx.now_us = now;
    ctx.release_us = now;
    driver.Step(ctx);
    if (const auto f = fixes->Latest(); f && f->header.seq != seq) {
      seq = f->header.seq;
      published.push_back(f->payload);
    }
  }
  // One per epoch (the last one, cut after its GGA, once the line has gone quiet).
  EXPECT_GE(published.size(), 22u);
  EXPECT_LE(published.size(), 24u);
  // gpsd's TPV for 17:19:26: 44.069010500, -121.314246333, MSL 1147.2 m.
  bool found = false;
  for (const auto& f : published) {
    if (!f.has_fix || std::abs(f.lat_deg - 44.0690105) > 1e-9) continue;
    found = true;
    EXPECT_NEAR(f.lon_deg, -121.314246333, 1e-9);
    EXPECT_NEAR(f.alt_msl_m, 1147.2, 0.01);
    EXPECT_GT(f.sats_used, 3);
  }
  EXPECT_TRUE(found);
  ASSERT_TRUE(stats->Latest());
  EXPECT_GT(stats->Latest()->payload.bytes, 10'000);
}

}  // namespace
}  // namespace autopilot::app
