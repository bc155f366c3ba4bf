// The robot's lidar odometry on scans rendered by sim::World (the X4's revolution, sample by
// sample from the moving car): a person walking beside the car at its speed for 20 s.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/sim/world.hpp"
#include "osm_writer.hpp"

namespace autopilot::sim {
namespace {

using estimation::LidarOdometry;

constexpr double kPi = 3.14159265358979323846;

// A service road along y = 0 with buildings of uneven size and spacing on both sides, 4-9 m
// from its centre: a campus street.
World Street() {
  testing::OsmWriter w;
  w.Way({w.Node(-20, 0), w.Node(80, 0)}, testing::Tag("highway", "service"));
  const std::string building = testing::Tag("building", "yes");
  const double north[][2] = {{0, 8}, {11, 15}, {19, 30}, {34, 37}, {41, 55}, {59, 70}};
  const double south[][2] = {{-5, 6}, {9, 20}, {24, 27}, {31, 44}, {48, 60}, {63, 75}};
  int i = 0;
  for (const auto& b : north) w.Box(b[0], 4.5 + (i++ % 3), b[1], 12.0, building);
  for (const auto& b : south) w.Box(b[0], -12.0, b[1], -5.0 - (i++ % 2), building);
  World::Options o;
  o.origin = {52.1, 4.3, 10.0};
  o.parked_cars = o.bins = o.kerbs = o.pedestrians = 0;
  auto world = World::FromOsmXml(w.Xml(), o);
  EXPECT_TRUE(world.ok()) << world.status().ToString();
  return std::move(world).value();
}

struct Reading {
  double speed_mps = 0.0;  // Mean over the valid increments' time.
  int valid = 0;
};

// Drives east at `speed_mps` from x = 0; after 3 s a person joins, 0.8 m to the right and 0.3 m
// ahead, and walks at the same speed for 20 s. X4 revolutions of 720 samples at 7 Hz, 10 m
// range, each sample cast from the car's pose at its own time. The prior is the car's speed
// 20 % low. The reading covers the 20 s beside the person.
Reading Drive(LidarOdometry::Matcher matcher, double speed_mps) {
  World world = Street();
  LidarOdometry::Options o;
  o.matcher = matcher;
  o.scan_to_map.map_radius_m = o.max_range_m;
  auto odo = LidarOdometry::Create(o);
  EXPECT_TRUE(odo.ok()) << odo.status().ToString();
  const int samples = 720;
  const double revolution_s = 1.0 / 7.0, dt_s = revolution_s / samples;
  double t_s = 0.0, x_m = 0.0;
  double travelled_m = 0.0, timed_s = 0.0;
  Reading reading;
  const estimation::MotionPrior prior{true, 0.8 * speed_mps, 0.0};
  const int alone = 21;                   // 3 s.
  for (int rev = 0; rev < alone + 140; ++rev) {
    if (rev == alone) {
      world.AddCrossing({x_m + 0.3, -0.8}, {x_m + 0.3 + speed_mps * 25.0, -0.8}, speed_mps);
    }
    std::vector<double> angles, ranges;
    const auto start_us = static_cast<int64_t>(std::llround(t_s * 1e6));
    for (int i = 0; i < samples; ++i) {
      const double a = -kPi + 2.0 * kPi * i / samples;
      const RayHit hit = world.RayCast(x_m, 0.0, a, 10.0);
      angles.push_back(a);
      ranges.push_back(hit.hit ? hit.range_m : std::nan(""));
      world.Step(dt_s);
      t_s += dt_s;
      x_m += speed_mps * dt_s;
    }
    const auto end_us = static_cast<int64_t>(std::llround((t_s - dt_s) * 1e6));
    const auto result =
        (*odo)->Process(LidarOdometry::FromRevolution(angles, ranges, start_us, end_us), prior);
    if (!result.valid || rev <= alone) continue;
    ++reading.valid;
    travelled_m += result.increment.dx_m;
    timed_s += static_cast<double>(result.increment.t1_us - result.increment.t0_us) * 1e-6;
  }
  reading.speed_mps = timed_s > 0.0 ? travelled_m / timed_s : 0.0;
  return reading;
}

TEST(LidarOdometryWalker, APersonBesideTheCarDoesNotHoldTheScanToMapOdometryStill) {
  const double speed_mps = 1.1;
  const Reading map = Drive(LidarOdometry::Matcher::kScanToMap, speed_mps);
  const Reading key = Drive(LidarOdometry::Matcher::kKeyscan, speed_mps);
  std::printf("speed beside a walker over 20 s: truth %.3f m/s, scan-to-map %.3f (%d valid), "
              "keyscan %.3f (%d valid)\n",
              speed_mps, map.speed_mps, map.valid, key.speed_mps, key.valid);
  EXPECT_GT(map.valid, 120);
  EXPECT_NEAR(map.speed_mps, speed_mps, 0.1 * speed_mps);
  // The scene bites: against its keyscan the odometry reads the person's standstill.
  EXPECT_LT(key.speed_mps, 0.9 * speed_mps);
}

}  // namespace
}  // namespace autopilot::sim
