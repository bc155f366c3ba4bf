// The speed from the motor's duty: measured only while the duty is steady, with its standard
// deviation; a motor 8 % faster than its duty map is learned from the lidar odometry's forward
// motion, and odometry over a change of duty or too uncertain teaches nothing.

#include "autopilot/estimation/motor_speed.hpp"

#include <gtest/gtest.h>

#include <random>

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

}  // namespace
}  // namespace autopilot::estimation
