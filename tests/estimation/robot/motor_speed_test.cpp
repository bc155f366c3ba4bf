// The speed from the motor's duty: measured only while the duty is steady, with its standard
// deviation; a motor 8 % faster than its duty map is learned from the lidar odometry's forward
// motion, and odometry over a change of duty or too uncertain teaches nothing; the receiver's
// Doppler ground speed, where there is one, teaches instead of the odometry.

#include "autopilot/estimation/motor_speed.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace autopilot::estimation {
namespace {

constexpr std::int64_t kStepUs = 10'000;  // MEGA_STATE at 100 Hz

TEST(MotorSpeedTest, MeasuresOnlyASteadyDutyAtItsRate) {
  MotorSpeed m({});
  int samples = 0;
  std::optional<MotorSpeedSample> last;
  for (std::int64_t t = 0; t <= 2'000'000; t += kStepUs) {
    const double duty = t < 1'000'000 ? 0.0 : 0.5;  // 0.75 m/s by the map from t = 1 s
    if (auto s = m.OnDuty(t, duty, true)) {
      ++samples;
      last = s;
      EXPECT_GE(s->t_us, 1'500'000) << "before the 0.5 s settle";
    }
  }
  // 1.5-2.0 s at 10 Hz.
  EXPECT_EQ(samples, 6);
  ASSERT_TRUE(last);
  EXPECT_DOUBLE_EQ(last->speed_mps, 0.75);
  const double sd = 0.1 + 0.15 * 0.75;
  EXPECT_NEAR(last->variance_m2ps2, sd * sd, 1e-12);
  // An invalid reading or a change of duty starts the settling again.
  EXPECT_FALSE(m.OnDuty(2'010'000, 0.5, false));
  EXPECT_FALSE(m.OnDuty(2'100'000, 0.5, true));
  EXPECT_FALSE(m.OnDuty(2'200'000, 0.8, true));  // a new duty ...
  EXPECT_FALSE(m.OnDuty(2'600'000, 0.8, true));  // ... not settled yet
  const auto settled = m.OnDuty(2'700'000, 0.8, true);
  ASSERT_TRUE(settled);
  EXPECT_DOUBLE_EQ(settled->speed_mps, 1.2);
  // Reverse measures a negative speed.
  MotorSpeed r({});
  std::optional<MotorSpeedSample> back;
  for (std::int64_t t = 0; t <= 1'000'000; t += kStepUs) {
    if (auto s = r.OnDuty(t, -0.2, true)) back = s;
  }
  ASSERT_TRUE(back);
  EXPECT_DOUBLE_EQ(back->speed_mps, -0.3);
}

TEST(MotorSpeedTest, LearnsAMotorFasterThanItsDutyMapFromTheOdometry) {
  MotorSpeed m({});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.003);  // ICP's forward noise, m a scan
  const double true_gain = 1.08;
  const double duty = 0.8 / 1.5;  // 0.8 m/s by the map, 0.864 m/s in truth
  std::int64_t last_scan_us = 0;
  std::optional<MotorSpeedSample> s;
  for (std::int64_t t = 0; t <= 20'000'000; t += kStepUs) {
    if (auto v = m.OnDuty(t, duty, true)) s = v;
    if (t - last_scan_us >= 142'000) {  // the X4 at 7 Hz, scan to scan
      const double dt_s = static_cast<double>(t - last_scan_us) * 1e-6;
      m.OnOdometry(last_scan_us, t, true_gain * 0.8 * dt_s + noise(rng), 1e-4);
      last_scan_us = t;
    }
  }
  EXPECT_GT(m.learned(), 100);
  EXPECT_NEAR(m.gain(), true_gain, 0.01);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->speed_mps, 0.864, 0.01);
}

TEST(MotorSpeedTest, OdometryOverAChangeOfDutyOrTooUncertainTeachesNothing) {
  MotorSpeed m({});
  for (std::int64_t t = 0; t <= 1'000'000; t += kStepUs) (void)m.OnDuty(t, 0.5, true);
  m.OnOdometry(900'000, 1'000'000, 0.2, 1e-4);  // 2 m/s: learned (clamped to 1.5)
  EXPECT_EQ(m.learned(), 1);
  const double g = m.gain();
  m.OnOdometry(800'000, 1'000'000, 0.15, 0.01);   // too uncertain along x
  m.OnOdometry(990'000, 1'000'000, 0.008, 1e-4);  // under 0.1 s
  (void)m.OnDuty(1'010'000, 0.7, true);           // the duty changes ...
  m.OnOdometry(950'000, 1'100'000, 0.15, 1e-4);   // ... inside this interval
  EXPECT_EQ(m.learned(), 1);
  EXPECT_DOUBLE_EQ(m.gain(), g);
  MotorSpeed::Options bad;
  bad.stddev_mps = 0.0;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_TRUE(MotorSpeed::Options{}.Validate().ok());
}

// Along a featureless way the lidar odometry reads almost no motion with a small variance (a
// degenerate match); with the receiver's Doppler speed coming, that teaches nothing and the gain
// is the Doppler's. When the ground speed stops (an outage), the odometry teaches again.
TEST(MotorSpeedTest, TheGroundSpeedTeachesAndADegenerateOdometryThenDoesNot) {
  MotorSpeed m({});
  const double true_gain = 0.92;
  std::int64_t last_scan_us = 0;
  for (std::int64_t t = 0; t <= 20'000'000; t += kStepUs) {
    (void)m.OnDuty(t, 0.5, true);                                // nominal 0.75 m/s
    if (t % 200'000 == 0) m.OnGroundSpeed(t, true_gain * 0.75);  // 5 Hz
    if (t - last_scan_us >= 143'000) {
      m.OnOdometry(last_scan_us, t, 0.01, 1e-4);  // ~0.07 m/s: a degenerate match
      last_scan_us = t;
    }
  }
  std::printf("[ motor ] gain %.3f from the ground speed (true %.2f), %d samples\n", m.gain(),
              true_gain, m.learned());
  EXPECT_NEAR(m.gain(), true_gain, 0.005);
  // The receiver goes quiet: after ground_speed_hold_s the odometry teaches (here, wrongly).
  for (std::int64_t t = 20'010'000; t <= 24'000'000; t += kStepUs) {
    (void)m.OnDuty(t, 0.5, true);
    if (t - last_scan_us >= 143'000) {
      m.OnOdometry(last_scan_us, t, 0.01, 1e-4);
      last_scan_us = t;
    }
  }
  EXPECT_LT(m.gain(), 0.8);
  // A standing or invalid teacher teaches nothing.
  const double g = m.gain();
  m.OnGroundSpeed(24'000'000, -1.0);
  m.OnGroundSpeed(24'000'000, std::nan(""));
  EXPECT_DOUBLE_EQ(m.gain(), g);
}

// The lag model measures through a step of duty: 0 -> 0.5 (0.75 m/s) at t = 0 with a 0.25 s
// time constant and a 1.5 m/s^2 cap gives 1.5 t up to 0.375 m/s at 0.25 s, then
// 0.75 - 0.375 exp(-(t - 0.25) / 0.25); the standard deviation is widest early in the step.
TEST(MotorSpeedTest, TheLagModelMeasuresThroughAStepOfDuty) {
  MotorSpeed::Options o;
  o.time_constant_s = 0.25;
  o.max_accel_mps2 = 1.5;
  MotorSpeed m(o);
  (void)m.OnDuty(-kStepUs, 0.0, true);
  std::vector<MotorSpeedSample> got;
  for (std::int64_t t = 0; t <= 2'000'000; t += kStepUs) {
    if (auto v = m.OnDuty(t, 0.5, true)) got.push_back(*v);
  }
  ASSERT_GE(got.size(), 19u);  // 10 Hz through the step
  double worst = 0.0;
  for (const MotorSpeedSample& v : got) {
    const double t = static_cast<double>(v.t_us) * 1e-6;
    const double expect = t <= 0.25 ? 1.5 * t : 0.75 - 0.375 * std::exp(-(t - 0.25) / 0.25);
    worst = std::max(worst, std::abs(v.speed_mps - expect));
  }
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(got.front().variance_m2ps2, 4.0 * got.back().variance_m2ps2);
  // Settled: the steady measurement's standard deviation.
  EXPECT_NEAR(std::sqrt(got.back().variance_m2ps2), o.stddev_mps + o.stddev_fraction * 0.75, 1e-3);
  // The motor off again: the model runs down, then nothing (the zero-velocity update's turn).
  std::optional<MotorSpeedSample> last;
  for (std::int64_t t = 2'010'000; t <= 4'000'000; t += kStepUs) {
    if (auto v = m.OnDuty(t, 0.0, true)) last = v;
  }
  ASSERT_TRUE(last.has_value());
  EXPECT_LT(last->t_us, 3'000'000);
  EXPECT_FALSE(m.OnDuty(4'010'000, 0.0, true).has_value());
  o.time_constant_s = 6.0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::estimation
