#include <gtest/gtest.h>

#include <cmath>

#include "firmware/core/motor.h"
#include "firmware/core/sensors.h"
#include "firmware/core/steering.h"

namespace autopilot::firmware {
namespace {

TEST(MotorRamp, AccelerationLimitPerTick) {
  MotorRamp m(MotorOptions{});  // 1500 mm/s full, 10 permille/tick
  EXPECT_EQ(m.TargetDuty(750), 500);
  EXPECT_EQ(m.TargetDuty(-3000), -1000);
  for (int tick = 1; tick <= 50; ++tick) {
    const MotorOutput o = m.Update(true, 750, false);
    ASSERT_EQ(o.duty_permille, std::min(10 * tick, 500)) << tick;
    EXPECT_EQ(o.mode, kMotorForward);
    EXPECT_EQ(o.enable_permille, o.duty_permille);
  }
  EXPECT_EQ(m.Update(true, 750, false).duty_permille, 500);
  // Slowing down is immediate by default; reversing passes through zero then ramps.
  EXPECT_EQ(m.Update(true, 150, false).duty_permille, 100);
  const MotorOutput r = m.Update(true, -750, false);
  EXPECT_EQ(r.duty_permille, -10);
  EXPECT_EQ(r.mode, kMotorReverse);
  EXPECT_EQ(r.enable_permille, 10);
}

TEST(MotorRamp, DecelerationLimitWhenSet) {
  MotorOptions o;
  o.accel_permille_per_tick = 1000;
  o.decel_permille_per_tick = 100;
  MotorRamp m(o);
  EXPECT_EQ(m.Update(true, 1500, false).duty_permille, 1000);
  EXPECT_EQ(m.Update(true, -1500, false).duty_permille, 900);
  for (int i = 0; i < 8; ++i) m.Update(true, -1500, false);
  EXPECT_EQ(m.duty_permille(), 100);
  EXPECT_EQ(m.Update(true, -1500, false).duty_permille, -1000);  // reaches 0, then full accel
}

TEST(MotorRamp, NotArmedStopsAtOnceAndCoasts) {
  MotorRamp m(MotorOptions{});
  for (int i = 0; i < 30; ++i) m.Update(true, 1500, true);
  ASSERT_EQ(m.duty_permille(), 300);
  const MotorOutput o = m.Update(false, 1500, true);
  EXPECT_EQ(o.duty_permille, 0);
  EXPECT_EQ(o.enable_permille, 0);
  EXPECT_EQ(o.mode, kMotorCoast);
  // Re-armed: ramps from zero, not from the old duty.
  EXPECT_EQ(m.Update(true, 1500, false).duty_permille, 10);
}

TEST(MotorRamp, BrakeOrCoastAtZero) {
  MotorRamp m(MotorOptions{});
  const MotorOutput brake = m.Update(true, 0, true);
  EXPECT_EQ(brake.mode, kMotorBrake);
  EXPECT_EQ(brake.enable_permille, 1000);
  EXPECT_EQ(brake.duty_permille, 0);
  const MotorOutput coast = m.Update(true, 0, false);
  EXPECT_EQ(coast.mode, kMotorCoast);
  EXPECT_EQ(coast.enable_permille, 0);
  // Brake only at zero duty: while moving the flag does not short the motor.
  EXPECT_EQ(m.Update(true, 300, true).mode, kMotorForward);
}

TEST(Steering, DefaultsMapAngleToTicksLikeTheSimulatedServo) {
  const Calibration c;
  ASSERT_EQ(c.Validate(), nullptr);
  EXPECT_EQ(TicksFromSteering(c, 0), 2048);
  EXPECT_EQ(TicksFromSteering(c, 200), 2048 + 150);  // 750 ticks per rad
  EXPECT_EQ(TicksFromSteering(c, -200), 2048 - 150);
  EXPECT_EQ(TicksFromSteering(c, 2000), c.left_ticks);  // clamped
  EXPECT_EQ(TicksFromSteering(c, -2000), c.right_ticks);
}

TEST(Steering, AsymmetricCalibrationRoundTrip) {
  Calibration c;
  c.centre_ticks = 2100;
  c.left_ticks = 1700;  // mounted the other way round: left is fewer ticks
  c.right_ticks = 2600;
  c.left_mrad = 350;
  c.right_mrad = -420;
  ASSERT_EQ(c.Validate(), nullptr);
  EXPECT_EQ(TicksFromSteering(c, 350), 1700);
  EXPECT_EQ(TicksFromSteering(c, -420), 2600);
  EXPECT_EQ(c.MinTicks(), 1700);
  EXPECT_EQ(c.MaxTicks(), 2600);
  for (int mrad = -420; mrad <= 350; mrad += 7) {
    const uint16_t ticks = TicksFromSteering(c, static_cast<int16_t>(mrad));
    EXPECT_NEAR(SteeringFromTicks(c, ticks), mrad, 1) << mrad;
  }
}

TEST(Steering, ValidateRejectsInconsistentCalibrations) {
  Calibration c;
  c.left_ticks = c.centre_ticks;
  EXPECT_NE(c.Validate(), nullptr);
  c = Calibration();
  c.right_ticks = 2500;  // same side as left
  EXPECT_NE(c.Validate(), nullptr);
  c = Calibration();
  c.left_mrad = -10;
  EXPECT_NE(c.Validate(), nullptr);
  c = Calibration();
  c.left_ticks = 5000;
  EXPECT_NE(c.Validate(), nullptr);
}

TEST(Eeprom, RoundTripAndRejection) {
  Calibration c;
  c.centre_ticks = 2000;
  c.left_ticks = 2400;
  c.right_ticks = 1650;
  c.left_mrad = 380;
  c.right_mrad = -410;
  uint8_t record[kEepromRecordSize];
  EncodeEepromRecord(c, record);
  Calibration back;
  ASSERT_EQ(DecodeEepromRecord(record, &back), kEepromOk);
  EXPECT_EQ(back.centre_ticks, 2000);
  EXPECT_EQ(back.left_ticks, 2400);
  EXPECT_EQ(back.right_ticks, 1650);
  EXPECT_EQ(back.left_mrad, 380);
  EXPECT_EQ(back.right_mrad, -410);

  const Calibration defaults;
  for (size_t i = 0; i < kEepromRecordSize; ++i) {
    uint8_t bad[kEepromRecordSize];
    std::copy(record, record + kEepromRecordSize, bad);
    bad[i] ^= 0x10;
    EXPECT_NE(DecodeEepromRecord(bad, &back), kEepromOk) << "byte " << i;
    EXPECT_EQ(back.centre_ticks, defaults.centre_ticks);
  }
  uint8_t blank[kEepromRecordSize];
  std::fill(blank, blank + kEepromRecordSize, 0xff);
  EXPECT_EQ(DecodeEepromRecord(blank, &back), kEepromBlank);
  EXPECT_EQ(back.left_ticks, defaults.left_ticks);

  // Good CRC over bad values: still the defaults.
  Calibration invalid;
  invalid.right_ticks = 2300;
  EncodeEepromRecord(invalid, record);
  EXPECT_EQ(DecodeEepromRecord(record, &back), kEepromBadValues);
  EXPECT_EQ(back.right_ticks, defaults.right_ticks);
}

// The data-sheet fit, independently: d_cm = 12.08 * V^-1.058.
double CurveMm(uint16_t adc) { return 120.8 * std::pow(adc * 5.0 / 1023.0, -1.058); }

TEST(Sensors, IrCurve) {
  // Points of the curve: 2.0 V ~ 58 mm, 1.0 V = 120.8 mm, 0.5 V ~ 251 mm.
  EXPECT_NEAR(IrMmFromAdc(409), 58.3, 1.0);
  EXPECT_NEAR(IrMmFromAdc(205), 120.3, 1.0);
  EXPECT_NEAR(IrMmFromAdc(102), 251.6, 1.5);
  for (uint16_t adc = 60; adc <= 1023; adc += 13) {
    const double want = CurveMm(adc);
    if (want > 300.0) {
      EXPECT_EQ(IrMmFromAdc(adc), 0) << adc;
    } else {
      EXPECT_NEAR(IrMmFromAdc(adc), want, 0.6) << adc;
    }
  }
  EXPECT_EQ(IrMmFromAdc(0), 0);                     // no return: nothing in range
  EXPECT_EQ(IrMmFromAdc(10), 0);                    // below 0.05 V
  EXPECT_EQ(IrMmFromAdc(70), 0);                    // 0.34 V: beyond 30 cm
  EXPECT_EQ(IrMmFromAdc(4000), IrMmFromAdc(1023));  // out-of-range ADC clamps
}

TEST(Sensors, BatteryCurrentTemperature) {
  EXPECT_EQ(AdcMv(1023), 5000);
  EXPECT_EQ(BatteryMainMv(1023), 30000);
  EXPECT_NEAR(BatteryMainMv(860), 25.2 * 1000, 20);  // 860 counts = 4.203 V at the pin
  EXPECT_NEAR(BatteryAuxMv(757), 11.1 * 1000, 15);
  EXPECT_NEAR(CurrentMaFromAdc(512), 0, 50);     // 2.5 V: 0 A; one count is 49 mA
  EXPECT_NEAR(CurrentMaFromAdc(614), 5000, 50);  // 3.0 V: +5 A
  EXPECT_NEAR(CurrentMaFromAdc(409), -5000, 50);
  EXPECT_NEAR(BoardTempCdegFromAdc(174), 3500, 10);  // 0.85 V: 35 C
  EXPECT_NEAR(BoardTempCdegFromAdc(0), -5000, 1);
}

TEST(Sensors, BumpDebounce) {
  BumpDebouncer d(BumpDebounceOptions{});  // 3 samples
  EXPECT_FALSE(d.Update(true));
  EXPECT_FALSE(d.Update(false));  // a bounce restarts the count
  EXPECT_FALSE(d.Update(true));
  EXPECT_FALSE(d.Update(true));
  EXPECT_TRUE(d.Update(true));
  EXPECT_TRUE(d.Update(false));
  EXPECT_TRUE(d.Update(false));
  EXPECT_FALSE(d.Update(false));
}

TEST(Sensors, ImuBlocksAndMagnetometerRemap) {
  const uint8_t block[14] = {0x20, 0x00, 0xff, 0xfe, 0x00, 0x10,   // accel 8192, -2, 16
                             0x12, 0x34,                           // temperature
                             0x00, 0x41, 0x80, 0x00, 0x7f, 0xff};  // gyro 65, -32768, 32767
  int16_t accel[3];
  int16_t gyro[3];
  ParseMpuBlock(block, accel, gyro);
  EXPECT_EQ(accel[0], 8192);
  EXPECT_EQ(accel[1], -2);
  EXPECT_EQ(accel[2], 16);
  EXPECT_EQ(gyro[0], 65);
  EXPECT_EQ(gyro[1], -32768);
  EXPECT_EQ(gyro[2], 32767);
  // ST1 ready, HX = 100, HY = -200, HZ = 300 (little-endian), ST2 ok.
  const uint8_t mag_block[8] = {0x01, 100, 0, 0x38, 0xff, 0x2c, 0x01, 0x10};
  int16_t mag[3];
  ASSERT_TRUE(ParseAk8963Block(mag_block, mag));
  EXPECT_EQ(mag[0], -200);  // accel x = mag y
  EXPECT_EQ(mag[1], 100);   // accel y = mag x
  EXPECT_EQ(mag[2], -300);  // accel z = -mag z
  uint8_t overflow[8];
  std::copy(mag_block, mag_block + 8, overflow);
  overflow[7] = 0x08;
  EXPECT_FALSE(ParseAk8963Block(overflow, mag));
  uint8_t not_ready[8];
  std::copy(mag_block, mag_block + 8, not_ready);
  not_ready[0] = 0;
  EXPECT_FALSE(ParseAk8963Block(not_ready, mag));
}

}  // namespace
}  // namespace autopilot::firmware
