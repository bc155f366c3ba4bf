// The lidar_driver node driven through its channels: the X4's bytes in on LIDAR_RX (the
// simulator's YDLIDAR X4, answering what the driver writes on LIDAR_TX), revolutions out on
// SCAN and the driver's counters on LIDAR_STATS, on a virtual clock.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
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

}  // namespace
}  // namespace autopilot::app
