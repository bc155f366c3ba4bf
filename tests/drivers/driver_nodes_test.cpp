// The driver nodes driven through their channels on a virtual clock. lidar_driver: the X4's
// bytes in on LIDAR_RX (the simulator's YDLIDAR X4, answering what the driver writes on
// LIDAR_TX), revolutions out on SCAN and the counters on LIDAR_STATS. gnss_driver: a real
// NEO-M8N capture (tests/data/gnss_neo_m8n) in on GNSS_RX, one GNSS_FIX per epoch out, checked
// against gpsd's reference decode. mega_link: the simulator's Mega (its firmware's behaviour,
// speaking the link protocol) on LINK_RX / LINK_TX, DRIVE_COMMAND and SAFETY_STATUS in, IMU and
// MEGA_STATE out. camera_driver: a recorded folder through the RGB-D camera, DEPTH_IMAGE out at
// its rate and CAMERA_STATS.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/config/channels.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/drivers/byte_io.hpp"
#include "autopilot/drivers/camera.hpp"
#include "autopilot/drivers/sensor_drivers.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/mega_model.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::drivers {

using namespace autopilot::config;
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

// The Mega's side: the simulator's model of the firmware, stepped every 10 ms on what the
// driver wrote; its telemetry goes back on LINK_RX. `ir_m` is what the IR rangers see.
class LinkNodeRig {
 public:
  LinkNodeRig() : registry_(clock_), mega_(sim::MegaModelOptions{}, 7) {
    rx_ = &registry_.AddFifo<ByteChunk>(ChannelSpecOf(kLinkRx), 4096);
    tx_ = &registry_.AddFifo<ByteChunk>(ChannelSpecOf(kLinkTx), 64);
    drive_ = &registry_.AddLatest<autopilot::drive_command_t>(
        ChannelSpecOf(kDriveCommand), telemetry::LcmEncoder<autopilot::drive_command_t>());
    safety_ = &registry_.AddLatest<autopilot::safety_status_t>(
        ChannelSpecOf(kSafetyStatus), telemetry::LcmEncoder<autopilot::safety_status_t>());
    imu_ = &registry_.AddLatest<autopilot::imu_t>(ChannelSpecOf(kImu),
                                                  telemetry::LcmEncoder<autopilot::imu_t>());
    state_ = &registry_.AddLatest<autopilot::mega_state_t>(
        ChannelSpecOf(kMegaState), telemetry::LcmEncoder<autopilot::mega_state_t>());
    stats_ = &registry_.AddLatest<autopilot::driver_stats_t>(
        ChannelSpecOf(kLinkStats), telemetry::LcmEncoder<autopilot::driver_stats_t>());
    io_ = std::make_unique<ChannelByteIo>(rx_, tx_);
    driver_ = std::make_unique<LinkDriver>(io_.get(), drive_, safety_, imu_, state_, stats_);
  }

  // `seconds` of 10 ms steps; the gate's command (when `drive`) is published each step.
  void Run(double seconds, std::optional<autopilot::drive_command_t> drive, double ir_m = -1.0) {
    const int steps = static_cast<int>(std::lround(seconds * 100.0));
    for (int i = 0; i < steps; ++i) {
      clock_.AdvanceTo(clock_.NowUs() + 10'000);
      const core::TimeUs now = clock_.NowUs();
      if (drive) drive_->Publish(now, *drive);
      core::TaskContext ctx;
      ctx.now_us = now;
      ctx.release_us = now;
      driver_->Step(ctx);
      while (const auto m = tx_->Pop()) mega_.ReceiveFromHost(m->payload.bytes, now);
      sim::MegaSensorInputs in;
      for (double& r : in.ir_range_m) r = ir_m;
      std::vector<std::uint8_t> out;
      command_ = mega_.Step(now, sim::VehicleState{}, in, &out);
      if (!out.empty()) rx_->Publish(now, ByteChunk{now, std::move(out)});
    }
  }
  void ClearLatch() {
    autopilot::safety_status_t v{};
    v.clear_firmware_latch = true;
    safety_->Publish(clock_.NowUs(), v);
  }

  const core::LatestChannel<autopilot::imu_t>* imu() const { return imu_; }
  const core::LatestChannel<autopilot::mega_state_t>* state() const { return state_; }
  const core::LatestChannel<autopilot::driver_stats_t>* stats() const { return stats_; }
  const sim::VehicleCommand& command() const { return command_; }  // what the Mega drives

 private:
  core::VirtualClock clock_{0};
  core::ChannelRegistry registry_;
  sim::MegaModel mega_;
  core::FifoChannel<ByteChunk>* rx_ = nullptr;
  core::FifoChannel<ByteChunk>* tx_ = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* drive_ = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* safety_ = nullptr;
  core::LatestChannel<autopilot::imu_t>* imu_ = nullptr;
  core::LatestChannel<autopilot::mega_state_t>* state_ = nullptr;
  core::LatestChannel<autopilot::driver_stats_t>* stats_ = nullptr;
  std::unique_ptr<ChannelByteIo> io_;
  std::unique_ptr<LinkDriver> driver_;
  sim::VehicleCommand command_;
};

autopilot::drive_command_t Drive(float speed_mps, float steering_rad) {
  autopilot::drive_command_t d{};
  d.enabled = true;
  d.speed_mps = speed_mps;
  d.steering_rad = steering_rad;
  return d;
}

// The link's telemetry becomes IMU (gravity on z at rest) and MEGA_STATE at 100 Hz; the gate's
// command arms the firmware, which drives it; without one the firmware stays disarmed.
TEST(LinkDriverNodeTest, TelemetryInCommandsOutAndTheFirmwareArmsOnThem) {
  LinkNodeRig rig;
  rig.Run(1.0, std::nullopt);
  ASSERT_TRUE(rig.imu()->Latest());
  ASSERT_TRUE(rig.state()->Latest());
  EXPECT_GE(rig.imu()->Latest()->header.seq, 90);  // 100 Hz
  EXPECT_NEAR(rig.imu()->Latest()->payload.accel_mps2[2], 9.81, 0.5);
  EXPECT_EQ(rig.state()->Latest()->payload.firmware_state_name, "disarmed");
  EXPECT_TRUE(rig.state()->Latest()->payload.hello_received);
  EXPECT_DOUBLE_EQ(rig.command().speed_mps, 0.0);

  rig.Run(0.5, Drive(0.6f, 0.2f));
  EXPECT_EQ(rig.state()->Latest()->payload.firmware_state_name, "armed");
  EXPECT_NEAR(rig.command().speed_mps, 0.6, 1e-3);
  EXPECT_NEAR(rig.command().steering_rad, 0.2, 1e-3);
  EXPECT_GT(rig.state()->Latest()->payload.motor_duty, 0.1f);
  ASSERT_TRUE(rig.stats()->Latest());
  EXPECT_EQ(rig.stats()->Latest()->payload.bad_checksum, 0);

  // The gate goes quiet: the driver sends zero and disarms at once (a stale command must not
  // keep driving), before the firmware's own 200 ms timeout.
  rig.Run(0.1, std::nullopt);
  EXPECT_DOUBLE_EQ(rig.command().speed_mps, 0.0);
}

// An IR ranger nearer than the firmware's 0.12 m while driving latches a stop; MEGA_STATE says
// so with the IR faults and the ranges; the supervisor's clear (one per verdict) lifts it once
// the way is free, and the next command arms again.
TEST(LinkDriverNodeTest, AnIrStopLatchesAndTheSupervisorsClearLiftsIt) {
  LinkNodeRig rig;
  rig.Run(0.5, Drive(0.5f, 0.0f), 0.25);  // within the SHARP's 4-30 cm
  EXPECT_NEAR(rig.state()->Latest()->payload.ir_range_m[1], 0.25, 0.03);
  rig.Run(0.3, Drive(0.5f, 0.0f), 0.08);
  EXPECT_EQ(rig.state()->Latest()->payload.firmware_state_name, "stop_latched");
  EXPECT_NE(rig.state()->Latest()->payload.faults & 0x0e, 0);
  EXPECT_DOUBLE_EQ(rig.command().speed_mps, 0.0);
  rig.Run(0.3, Drive(0.5f, 0.0f), 0.25);  // the way is free, but the latch holds
  EXPECT_EQ(rig.state()->Latest()->payload.firmware_state_name, "stop_latched");
  rig.ClearLatch();
  rig.Run(0.3, Drive(0.5f, 0.0f), 0.25);
  EXPECT_EQ(rig.state()->Latest()->payload.firmware_state_name, "armed");
  EXPECT_NEAR(rig.command().speed_mps, 0.5, 1e-3);
}

// A recording of 30 Hz frames (64x48, depth in mm) in a folder.
std::filesystem::path RecordFolder(const std::string& name, int frames) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / name;
  std::filesystem::create_directories(dir);
  std::ofstream index(dir / "frames.csv");
  for (int k = 0; k < frames; ++k) {
    cv::Mat mm(48, 64, CV_16UC1, cv::Scalar(1000 + 10 * k));
    mm.at<std::uint16_t>(0, 0) = 0;  // no return
    cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(10, 20, 30 + k));
    const std::string cn = "c" + std::to_string(k) + ".png", dn = "d" + std::to_string(k) + ".png";
    EXPECT_TRUE(cv::imwrite((dir / cn).string(), bgr));
    EXPECT_TRUE(cv::imwrite((dir / dn).string(), mm));
    index << k / 30.0 << "," << cn << "," << dn << "\n";
  }
  return dir;
}

// 30 Hz frames out at the configured 10 Hz at most (the newest), depth in metres, the colour
// registered; CAMERA_STATS counts them and says when the recording has finished.
TEST(CameraDriverNodeTest, FramesOutAtItsRateInMetresAndItsStatsSaySo) {
  const std::filesystem::path dir = RecordFolder("camera_node", 30);
  core::VirtualClock clock(0);
  core::ChannelRegistry registry(clock);
  auto* frames = &registry.AddLatest<perception::DepthFrame>(ChannelSpecOf(kDepthImage));
  auto* stats = &registry.AddLatest<autopilot::driver_stats_t>(
      ChannelSpecOf(kCameraStats), telemetry::LcmEncoder<autopilot::driver_stats_t>());
  drivers::FolderOptions fo;
  fo.path = dir.string();
  drivers::RgbdCameraOptions co;
  co.width = 64;
  co.height = 48;
  auto camera = std::make_unique<drivers::RgbdCamera>(nullptr, drivers::MakeFolderSource(fo), co);
  CameraDriver driver(std::move(camera), 10.0, frames, stats);
  std::vector<core::TimeUs> times;
  std::int64_t seq = -1;
  for (int step = 0; step < 250; ++step) {  // 100 Hz for 2.5 s
    const core::TimeUs now = static_cast<core::TimeUs>(step) * 10'000;
    clock.AdvanceTo(now);
    core::TaskContext ctx;
    ctx.now_us = now;
    ctx.release_us = now;
    driver.Step(ctx);
    if (const auto f = frames->Latest(); f && f->header.seq != seq) {
      seq = f->header.seq;
      times.push_back(f->payload.time_us);
      ASSERT_EQ(f->payload.width, 64);
      ASSERT_EQ(f->payload.height, 48);
      EXPECT_FLOAT_EQ(f->payload.depth_m[0], 0.0f);  // no return stays none
      // Frame k: depth 1 m + 1 cm per frame, colour BGR (10, 20, 30 + k) given as RGB.
      const int k = static_cast<int>(std::lround((f->payload.depth_m[100] - 1.0f) * 100.0f));
      EXPECT_GE(k, 0);
      EXPECT_LT(k, 30);
      EXPECT_NEAR(f->payload.depth_m[100], 1.0 + 0.01 * k, 1e-4);
      ASSERT_EQ(f->payload.rgb.size(), 64u * 48u * 3u);
      EXPECT_EQ(f->payload.rgb[0], 30 + k);
      EXPECT_EQ(f->payload.rgb[1], 20);
      EXPECT_EQ(f->payload.rgb[2], 10);
    }
  }
  // One second of 30 Hz frames at 10 Hz at most: about 10, never two nearer than 0.9 / 10 s.
  EXPECT_GE(times.size(), 8u);
  EXPECT_LE(times.size(), 11u);
  for (std::size_t i = 1; i < times.size(); ++i) EXPECT_GE(times[i] - times[i - 1], 90'000);
  ASSERT_TRUE(stats->Latest());
  EXPECT_EQ(stats->Latest()->payload.packets, static_cast<std::int64_t>(times.size()));
  EXPECT_EQ(stats->Latest()->payload.state, "finished");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace autopilot::drivers
