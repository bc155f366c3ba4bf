#include "autopilot/calibration/steering_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "autopilot/sim/vehicle.hpp"

namespace autopilot::calibration {
namespace {

// The "hardware" the manoeuvre is driven through: a servo mounted off-centre with different
// gains per side, a motor with a deadband and different forward/reverse gains.
constexpr double kCentreTicks = 2071.0;
constexpr double kLeftTicksPerRad = 760.0;  // ticks above centre turn left
constexpr double kRightTicksPerRad = 700.0;
constexpr double kForwardDeadband = 90.0;  // permille
constexpr double kForwardGain = 0.0016;    // m/s per permille
constexpr double kReverseDeadband = -110.0;
constexpr double kReverseGain = 0.0014;

double TrueAngle(int ticks) {
  const double d = ticks - kCentreTicks;
  return d > 0 ? d / kLeftTicksPerRad : d / kRightTicksPerRad;
}

double TrueSpeed(double duty) {
  if (duty > kForwardDeadband) return kForwardGain * (duty - kForwardDeadband);
  if (duty < kReverseDeadband) return kReverseGain * (duty - kReverseDeadband);
  return 0.0;
}

// Steps of 3 s at 100 Hz through the simulated vehicle (servo slew, motor lag), measured with
// noise (speed 0.02 m/s, gyro 0.01 rad/s).
std::vector<ManoeuvreSample> Manoeuvre(std::mt19937& rng) {
  std::normal_distribution<double> speed_noise(0.0, 0.02);
  std::normal_distribution<double> gyro_noise(0.0, 0.01);
  sim::Vehicle vehicle(sim::VehicleOptions{});
  std::vector<std::pair<int, double>> steps;
  for (double duty : {300.0, 500.0, 700.0}) {
    for (int offset : {-300, -200, -100, -50, 0, 50, 100, 200, 300}) {
      steps.emplace_back(static_cast<int>(kCentreTicks) + offset, duty);
    }
  }
  for (int offset : {-150, 0, 150})
    steps.emplace_back(static_cast<int>(kCentreTicks) + offset, -400.0);
  for (int offset : {-150, 150})
    steps.emplace_back(static_cast<int>(kCentreTicks) + offset, -600.0);
  steps.emplace_back(static_cast<int>(kCentreTicks), 60.0);  // inside the deadband
  std::vector<ManoeuvreSample> log;
  double t = 0.0;
  for (const auto& [ticks, duty] : steps) {
    for (int i = 0; i < 300; ++i, t += 0.01) {
      vehicle.Step({TrueSpeed(duty), TrueAngle(ticks)}, 0.01);
      ManoeuvreSample s;
      s.time_s = t;
      s.servo_goal_ticks = ticks;
      s.duty_permille = duty;
      s.speed_mps = vehicle.state().speed_mps + speed_noise(rng);
      s.yaw_rate_radps = vehicle.state().yaw_rate_radps + gyro_noise(rng);
      log.push_back(s);
    }
  }
  return log;
}

// Tolerances: centre within 3 ticks, per-side gains within 3 %, the firmware's left/right
// ticks within 4 ticks of the truth at the written limits, deadbands within 10 permille, drive
// gains within 3 %.
TEST(SteeringCalibrationTest, RecoversServoAndDriveMapsFromManoeuvre) {
  std::mt19937 rng(21);
  auto calibrator = SteeringCalibrator::Create({});
  ASSERT_TRUE(calibrator.ok());
  const auto fit = calibrator->Fit(Manoeuvre(rng));
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  const SteeringCorrection& c = fit->correction;
  std::printf(
      "[ steering ] centre %.2f ticks (%.0f), left %.1f ticks/rad (%.0f), right %.1f (%.0f), "
      "limits %d / %d mrad at %d / %d ticks, rms %.4f rad over %d samples; forward deadband "
      "%.1f (%.0f) gain %.6f (%.6f), reverse deadband %.1f gain %.6f, rms %.3f m/s\n",
      fit->centre_ticks, kCentreTicks, fit->ticks_per_rad_left, kLeftTicksPerRad,
      fit->ticks_per_rad_right, kRightTicksPerRad, c.steering_left_mrad, c.steering_right_mrad,
      c.servo_left_ticks, c.servo_right_ticks, fit->steering_rms_rad, fit->steering_samples,
      c.forward_deadband_permille, kForwardDeadband, c.forward_mps_per_permille, kForwardGain,
      c.reverse_deadband_permille, c.reverse_mps_per_permille, fit->speed_rms_mps);
  EXPECT_NEAR(fit->centre_ticks, kCentreTicks, 3.0);
  EXPECT_NEAR(fit->ticks_per_rad_left, kLeftTicksPerRad, 0.03 * kLeftTicksPerRad);
  EXPECT_NEAR(fit->ticks_per_rad_right, kRightTicksPerRad, 0.03 * kRightTicksPerRad);
  EXPECT_NEAR(c.servo_left_ticks, kCentreTicks + kLeftTicksPerRad * c.steering_left_mrad / 1000.0,
              4.0);
  EXPECT_NEAR(c.servo_right_ticks,
              kCentreTicks + kRightTicksPerRad * c.steering_right_mrad / 1000.0, 4.0);
  // The largest commanded angles: 300/760 = 0.395 rad left, 300/700 = 0.429 rad right.
  EXPECT_NEAR(c.steering_left_mrad, 395, 15);
  EXPECT_NEAR(c.steering_right_mrad, -429, 15);
  EXPECT_NEAR(c.forward_deadband_permille, kForwardDeadband, 10.0);
  EXPECT_NEAR(c.forward_mps_per_permille, kForwardGain, 0.03 * kForwardGain);
  EXPECT_NEAR(c.reverse_deadband_permille, kReverseDeadband, 10.0);
  EXPECT_NEAR(c.reverse_mps_per_permille, kReverseGain, 0.03 * kReverseGain);
}

TEST(SteeringCalibrationTest, RejectsOneSidedOrStillManoeuvres) {
  std::mt19937 rng(22);
  auto log = Manoeuvre(rng);
  auto calibrator = SteeringCalibrator::Create({});
  ASSERT_TRUE(calibrator.ok());
  std::vector<ManoeuvreSample> left_only;
  for (const auto& s : log) {
    if (s.servo_goal_ticks >= static_cast<int>(kCentreTicks)) left_only.push_back(s);
  }
  const auto one_sided = calibrator->Fit(left_only);
  ASSERT_FALSE(one_sided.ok());
  EXPECT_NE(one_sided.status().message().find("side of centre"), std::string::npos)
      << one_sided.status().ToString();
  for (auto& s : log) s.speed_mps = 0.0;
  const auto still = calibrator->Fit(log);
  ASSERT_FALSE(still.ok());
  EXPECT_NE(still.status().message().find("too few steady samples"), std::string::npos);
  SteeringCalibrator::Options bad;
  bad.wheelbase_m = 0.0;
  EXPECT_FALSE(SteeringCalibrator::Create(bad).ok());
}

}  // namespace
}  // namespace autopilot::calibration
