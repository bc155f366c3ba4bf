#include "autopilot/sim/simulation.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <cstdio>

#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::sim {
namespace {

SimulationOptions CampusOptions() {
  SimulationOptions o;
  o.site_path = std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml";
  o.seed = 7;
  o.start_place = "Hale Library";
  o.gnss.time_known_s = 0;
  o.gnss.time_to_first_fix_s = 0;
  return o;
}

// The simulator's bytes through the real parsers give back its ground truth.
TEST(SimulationTest, LidarBytesParseIntoScansThatMatchTheWorld) {
  auto sim = Simulation::Create(CampusOptions());
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  Simulation& s = **sim;
  drivers::X4PacketParser parser;
  drivers::X4ScanAssembler assembler;
  std::vector<drivers::X4Packet> packets;
  std::vector<drivers::X4Scan> scans;
  s.HostToLidar(drivers::EncodeX4Command(drivers::X4Command::kStartScan), 0);
  for (core::TimeUs t = 0; t <= 2'000'000; t += 10'000) {
    DeviceBytes out;
    s.Step(t, &out);
    for (const auto& c : out.lidar) parser.Feed(c.bytes, c.time_us, &packets);
  }
  for (const auto& p : packets) assembler.AddPacket(p, &scans);
  ASSERT_GE(scans.size(), 12u);  // 7 Hz for 2 s
  EXPECT_EQ(parser.counters().bad_checksum, 0u);
  // Compare a complete revolution with ray casts from the (static) lidar pose.
  const drivers::X4Scan* full = nullptr;
  for (const auto& sc : scans) {
    if (sc.complete) {
      full = &sc;
      break;
    }
  }
  ASSERT_NE(full, nullptr);
  EXPECT_NEAR(full->scan_frequency_hz, 7.0, 0.1);
  EXPECT_NEAR(static_cast<double>(full->samples.size()), 5000.0 / 7.0, 5.0);
  const VehicleState& v = s.vehicle();
  const double lx = v.x_m + 0.12 * std::cos(v.yaw_rad);
  const double ly = v.y_m + 0.12 * std::sin(v.yaw_rad);
  int compared = 0;
  int within = 0;
  for (const auto& smp : full->samples) {
    const RayHit hit = s.world().RayCast(lx, ly, v.yaw_rad + smp.angle_rad, 10.0);
    if (!hit.hit || hit.range_m < 0.2 || smp.range_m == 0.0) continue;
    ++compared;
    // 0.5 % of range (1 sigma) and a 2 mm floor: 4 sigma; pedestrians may move in the meantime.
    if (std::abs(smp.range_m - hit.range_m) < std::max(0.008, 0.02 * hit.range_m) + 0.01) ++within;
  }
  ASSERT_GT(compared, 20) << "nothing within 10 m of the start pose to compare";
  EXPECT_GE(within, compared * 95 / 100);
}

TEST(SimulationTest, GnssBytesParseIntoFixesNearTheTruth) {
  SimulationOptions o = CampusOptions();
  o.start_place.clear();  // open sky: the receiver's nominal accuracy
  auto sim = Simulation::Create(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  Simulation& s = **sim;
  drivers::NmeaParser parser;
  std::vector<drivers::GnssFix> fixes;
  for (core::TimeUs t = 0; t <= 20'000'000; t += 10'000) {
    DeviceBytes out;
    s.Step(t, &out);
    for (const auto& c : out.gnss) {
      parser.Feed(std::string_view(reinterpret_cast<const char*>(c.bytes.data()), c.bytes.size()),
                  c.time_us, &fixes);
    }
  }
  parser.Flush(&fixes);
  EXPECT_NEAR(static_cast<double>(fixes.size()), 100.0, 2.0);  // 5 Hz for 20 s
  EXPECT_EQ(parser.counters().bad_checksum, 0u);
  const GeographicLib::LocalCartesian enu(47.25, 8.0, 480.0);
  int with_fix = 0;
  double max_err = 0;
  for (const auto& f : fixes) {
    if (!f.lat_deg || !f.lon_deg || f.quality.value_or(0) == 0) continue;
    ++with_fix;
    double x = 0, y = 0, z = 0;
    enu.Forward(*f.lat_deg, *f.lon_deg, 480.0, x, y, z);
    max_err = std::max(max_err, std::hypot(x - s.vehicle().x_m, y - s.vehicle().y_m));
  }
  EXPECT_GT(with_fix, 90);
  EXPECT_LT(max_err, 15.0);  // a receiver with ~2.5 m CEP, multipath included
}

// More NMEA a second than the UART carries (5 Hz of GGA, RMC, GSA and GSV at 9600 baud): the
// epochs queue in the receiver's transmit buffer, so a fix's last byte lags its measurement by
// at most the buffer's time on the line, and the sentences that do not fit are lost and
// counted. Without the bound the lag would grow for as long as the receiver runs.
TEST(SimulationTest, AnOverfullGnssLineLagsByAtMostItsBufferAndLosesTheRest) {
  SimulationOptions o = CampusOptions();
  o.start_place.clear();
  o.gnss_baud = 9600;
  o.gnss_tx_buffer_bytes = 2048;
  auto sim = Simulation::Create(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  Simulation& s = **sim;
  drivers::NmeaParser parser;
  std::vector<drivers::GnssFix> fixes;
  std::size_t bytes = 0;
  for (core::TimeUs t = 0; t <= 60'000'000; t += 10'000) {
    DeviceBytes out;
    s.Step(t, &out);
    for (const auto& c : out.gnss) {
      bytes += c.bytes.size();
      parser.Feed(std::string_view(reinterpret_cast<const char*>(c.bytes.data()), c.bytes.size()),
                  c.time_us, &fixes);
    }
  }
  ASSERT_GT(fixes.size(), 20u);
  const double buffer_s = 2048.0 * 10.0 / 9600.0;
  double max_lag_s = 0.0;
  for (const auto& f : fixes) {
    if (!f.unix_time_us) continue;
    const double measured_s = static_cast<double>(*f.unix_time_us - o.gnss.utc_at_zero_us) * 1e-6;
    max_lag_s = std::max(max_lag_s, static_cast<double>(f.receive_time_us) * 1e-6 - measured_s);
  }
  std::printf("[ uart ] 9600 baud, 5 Hz: %zu B in 60 s (%.0f %% of the line), %lld sentences "
              "lost, lag at most %.2f s\n",
              bytes, 100.0 * static_cast<double>(bytes) * 10.0 / (9600.0 * 60.0),
              static_cast<long long>(s.gnss_sentences_lost()), max_lag_s);
  EXPECT_GT(s.gnss_sentences_lost(), 100);
  EXPECT_LT(max_lag_s, buffer_s + 0.3);  // the buffer, the last sentence and the step
  EXPECT_GT(static_cast<double>(bytes), 0.95 * 9600.0 / 10.0 * 60.0);  // the line stays busy
}

TEST(SimulationTest, TheMegaDrivesTheVehicleAndTheSameSeedGivesTheSameBytes) {
  std::vector<std::uint8_t> first;
  SimulationOptions o = CampusOptions();
  o.start_place.clear();  // the longest road: open space ahead
  for (int run = 0; run < 2; ++run) {
    auto sim = Simulation::Create(o);
    ASSERT_TRUE(sim.ok());
    Simulation& s = **sim;
    std::vector<std::uint8_t> all;
    std::uint16_t seq = 0;
    for (core::TimeUs t = 0; t <= 3'000'000; t += 10'000) {
      if (t >= 500'000)
        s.HostToLink(drivers::EncodeLinkFrame(link::DriveCommand{600, 0, link::kDriveArm}, seq++),
                     t);
      DeviceBytes out;
      s.Step(t, &out);
      for (const auto* v : {&out.lidar, &out.gnss, &out.link}) {
        for (const auto& c : *v) all.insert(all.end(), c.bytes.begin(), c.bytes.end());
      }
    }
    EXPECT_EQ(s.firmware_state(), link::kArmed);
    EXPECT_NEAR(s.vehicle().speed_mps, 0.6, 0.01);
    EXPECT_FALSE(s.collision().collided);
    if (run == 0) {
      first = all;
    } else {
      EXPECT_TRUE(all == first) << "same seed, different bytes";
    }
  }
}

TEST(SimulationTest, DrivingIntoSomethingIsACollisionAndTheMegaLatchesAStop) {
  // Start near the library, facing its centre: its wall is ahead.
  SimulationOptions o = CampusOptions();
  {
    auto probe = Simulation::Create(o);
    ASSERT_TRUE(probe.ok());
    const auto library = (*probe)->world().FindPlace("Hale Library");
    ASSERT_TRUE(library.has_value());
    o.has_start_pose = true;
    o.start_x_m = (*probe)->vehicle().x_m;
    o.start_y_m = (*probe)->vehicle().y_m;
    o.start_yaw_rad =
        std::atan2(library->position.y_m - o.start_y_m, library->position.x_m - o.start_x_m);
  }
  auto sim = Simulation::Create(o);
  ASSERT_TRUE(sim.ok());
  Simulation& s = **sim;
  std::uint16_t seq = 0;
  for (core::TimeUs t = 0; t <= 20'000'000; t += 10'000) {
    s.HostToLink(drivers::EncodeLinkFrame(link::DriveCommand{600, 0, link::kDriveArm}, seq++), t);
    DeviceBytes out;
    s.Step(t, &out);
  }
  // The IR rangers see the wall and the Mega latches a stop by itself; the robot may still touch
  // it (the SHARP sensors see 4-30 cm, about what the robot needs to stop from 0.6 m/s).
  EXPECT_EQ(s.firmware_state(), link::kStopLatched);
  EXPECT_NEAR(s.vehicle().speed_mps, 0.0, 1e-6);
  if (s.collision().collided) {
    EXPECT_EQ(s.collision().with, "building");
  }
}

TEST(SimulationTest, UnknownStartPlaceIsAClearError) {
  SimulationOptions o = CampusOptions();
  o.start_place = "Atlantis";
  auto sim = Simulation::Create(o);
  ASSERT_FALSE(sim.ok());
  EXPECT_NE(sim.status().message().find("'Atlantis'"), std::string::npos);
}

TEST(SimulationTest, MissingSiteIsAClearError) {
  SimulationOptions o = CampusOptions();
  o.site_path = "/nonexistent/site.toml";
  auto sim = Simulation::Create(o);
  ASSERT_FALSE(sim.ok());
  EXPECT_NE(sim.status().message().find("/nonexistent/site.toml"), std::string::npos);
}

}  // namespace
}  // namespace autopilot::sim
