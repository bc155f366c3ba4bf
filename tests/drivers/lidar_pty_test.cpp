// The lidar driver shell reads the simulator's X4 bytes through a real pseudo-terminal, paced as
// a 128000-baud line, and comes back by itself after the device disappears and reappears.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/drivers/byte_io.hpp"
#include "autopilot/drivers/pty.hpp"
#include "autopilot/drivers/sensor_drivers.hpp"
#include "autopilot/drivers/serial_port.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::drivers {
namespace {

// Half a second of scanning at 7 Hz of a round room of 3 m radius, as the X4 sends it.
std::vector<std::uint8_t> ScanBytes() {
  drivers::X4Emitter emitter;
  std::vector<drivers::X4Chunk> chunks;
  emitter.OnHostBytes(drivers::EncodeX4Command(drivers::X4Command::kStartScan), 0, &chunks);
  emitter.Advance(
      500'000, [](double) { return 3.0; }, &chunks);
  std::vector<std::uint8_t> bytes;
  for (const auto& c : chunks) bytes.insert(bytes.end(), c.bytes.begin(), c.bytes.end());
  return bytes;
}

class Feeder {
 public:
  Feeder(const core::SteadyClock& clock, int fd) : writer_(fd, Options()), clock_(clock) {}
  void Send(const std::vector<std::uint8_t>& bytes) {
    writer_.WriteRealTime(bytes, clock_, 2'000'000);
  }

 private:
  static drivers::PacedWriterOptions Options() {
    drivers::PacedWriterOptions o;
    o.pacing.baud = 128000;
    return o;
  }
  drivers::PacedWriter writer_;
  const core::SteadyClock& clock_;
};

struct Rig {
  core::SteadyClock clock;
  core::ChannelRegistry registry{clock};
  core::LatestChannel<autopilot::scan_t>& scans =
      registry.AddLatest<autopilot::scan_t>({"SCAN", "autopilot.scan_t", 7.0, false});
  core::LatestChannel<autopilot::driver_stats_t>& stats =
      registry.AddLatest<autopilot::driver_stats_t>(
          {"LIDAR_STATS", "autopilot.driver_stats_t", 1.0, false});
  std::int64_t complete = 0;
  std::int64_t last_seq = -1;

  // Steps the driver at 100 Hz for `seconds`, counting complete scans of the 3 m room.
  void Run(LidarDriver* driver, double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    core::TaskContext ctx;
    while (std::chrono::steady_clock::now() < until) {
      ctx.now_us = clock.NowUs();
      driver->Step(ctx);
      if (const auto s = scans.Latest(); s && s->header.seq != last_seq) {
        last_seq = s->header.seq;
        if (s->payload.complete) {
          ++complete;
          for (float r : s->payload.range_m) EXPECT_NEAR(r, 3.0, 0.1);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
};

bool ReadStartCommand(drivers::PtyPair& pty) {
  std::uint8_t buf[64];
  const auto r = pty.ReadMaster(buf, 200'000);
  for (std::size_t i = 0; i + 1 < r.bytes; ++i) {
    if (buf[i] == 0xA5 && buf[i + 1] == 0x60) return true;
  }
  return false;
}

TEST(LidarPtyTest, ReadsThroughAPtyAndReconnectsAfterTheDeviceComesBack) {
  const std::filesystem::path dir = ::testing::TempDir() + "/lidar_pty";
  std::filesystem::create_directories(dir);
  const std::filesystem::path link = dir / "ttyLIDAR";
  auto a = drivers::PtyPair::Create();
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  std::filesystem::remove(link);
  std::filesystem::create_symlink(a->slave_path(), link);

  Rig rig;
  drivers::SerialPortOptions po;
  po.path = link.string();
  po.baud = 128000;
  po.reopen_period_s = 0.05;
  auto port = std::make_unique<drivers::SerialPort>(po, rig.clock);
  auto* raw_port = port.get();
  ASSERT_TRUE(raw_port->Open().ok());
  SourceByteIo io(std::move(port));
  LidarDriver driver(&io, {}, {}, &rig.scans, &rig.stats);

  const std::vector<std::uint8_t> bytes = ScanBytes();
  {
    core::TaskContext ctx;
    ctx.now_us = rig.clock.NowUs();
    driver.Step(ctx);  // sends the start command
  }
  EXPECT_TRUE(ReadStartCommand(*a));
  std::thread feed([&] {
    Feeder f(rig.clock, a->master_fd());
    f.Send(bytes);
  });
  rig.Run(&driver, 0.8);
  feed.join();
  EXPECT_GE(rig.complete, 2) << "half a second at 7 Hz holds 3 whole revolutions";
  const std::int64_t before = rig.complete;

  // Unplugged: the pty goes away. Plugged back in: a new pty behind the same path.
  a->Close();
  rig.Run(&driver, 0.2);
  auto b = drivers::PtyPair::Create();
  ASSERT_TRUE(b.ok());
  const std::filesystem::path tmp = dir / "ttyLIDAR.new";
  std::filesystem::remove(tmp);
  std::filesystem::create_symlink(b->slave_path(), tmp);
  std::filesystem::rename(tmp, link);
  rig.Run(&driver, 1.3);  // reopened; quiet for a second: the driver restarts the scan
  EXPECT_TRUE(ReadStartCommand(*b)) << "no start command after the reconnect";
  std::thread feed2([&] {
    Feeder f(rig.clock, b->master_fd());
    f.Send(bytes);
  });
  rig.Run(&driver, 0.8);
  feed2.join();
  EXPECT_GE(rig.complete - before, 2);
  EXPECT_EQ(raw_port->counters().reopens, 1u);
  EXPECT_EQ(io.State(), "open");
}

}  // namespace
}  // namespace autopilot::drivers
