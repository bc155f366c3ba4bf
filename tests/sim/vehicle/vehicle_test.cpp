#include "autopilot/sim/vehicle.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::sim {
namespace {

TEST(VehicleTest, StraightLineReachesCommandedSpeedWithLagAndLimit) {
  VehicleOptions o;
  Vehicle v(o);
  v.Step({1.0, 0.0}, 0.1);
  // Acceleration-limited at first: 1.5 m/s^2 for 0.1 s.
  EXPECT_NEAR(v.state().speed_mps, 0.15, 1e-9);
  for (int i = 0; i < 100; ++i) v.Step({1.0, 0.0}, 0.05);
  EXPECT_NEAR(v.state().speed_mps, 1.0, 1e-3);
  EXPECT_NEAR(v.state().y_m, 0.0, 1e-12);
  EXPECT_NEAR(v.state().yaw_rad, 0.0, 1e-12);
  // Commands above the limit are clamped.
  for (int i = 0; i < 200; ++i) v.Step({9.0, 0.0}, 0.05);
  EXPECT_NEAR(v.state().speed_mps, o.max_speed_mps, 1e-6);
}

TEST(VehicleTest, ConstantSteeringDrivesACircleOfTheBicycleRadius) {
  VehicleOptions o;
  VehicleState s0;
  s0.speed_mps = 1.0;
  s0.steering_rad = 0.3;
  Vehicle v(o, s0);
  const double radius = o.wheelbase_m / std::tan(0.3);
  const double period_s = 2 * M_PI * radius / 1.0;
  double max_err = 0;
  for (int i = 0; i < 1000; ++i) {
    v.Step({1.0, 0.3}, period_s / 1000);
    // Centre of the circle is at (0, radius).
    max_err =
        std::max(max_err, std::abs(std::hypot(v.state().x_m, v.state().y_m - radius) - radius));
  }
  EXPECT_LT(max_err, 1e-9);
  EXPECT_NEAR(v.state().x_m, 0.0, 1e-6);  // back at the start after one period
  EXPECT_NEAR(v.state().y_m, 0.0, 1e-6);
  EXPECT_NEAR(v.state().yaw_rate_radps, 1.0 / radius, 1e-9);
}

TEST(VehicleTest, SteeringSlewsAtTheServoRateAndStopsAtTheLimit) {
  VehicleOptions o;
  Vehicle v(o);
  v.Step({0.0, 0.4}, 0.1);
  EXPECT_NEAR(v.state().steering_rad, 0.3, 1e-9);  // 3 rad/s for 0.1 s
  v.Step({0.0, 1.0}, 1.0);
  EXPECT_NEAR(v.state().steering_rad, o.max_steering_rad, 1e-12);
  v.Step({0.0, std::nan("")}, 1.0);  // non-finite -> centre
  EXPECT_NEAR(v.state().steering_rad, 0.0, 1e-12);
}

TEST(VehicleTest, OptionsValidate) {
  VehicleOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.rear_overhang_m = 1.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_step_s = 0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::sim
