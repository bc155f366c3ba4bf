// Brings up the harness on tests/hil/test_firmware/hil_probe.c: each wire (UART0 both ways,
// UART2 + PG5 to the servo model, TWI to the IMU models, ADC, bump, motor pins) checked against
// values the test sets, in simulated time only.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <vector>

#include "simavr_harness.h"

namespace autopilot::hil {
namespace {

class HarnessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string elf = AUTOPILOT_HIL_PROBE_ELF;
    if (elf.empty() || !std::filesystem::exists(elf)) {
      GTEST_SKIP() << "probe firmware not built (avr-gcc missing?): '" << elf << "'";
    }
    HarnessOptions options;
    options.firmware_elf = elf;
    options.servo.initial_position_ticks = 2048;
    auto h = SimavrHarness::Create(options);
    ASSERT_TRUE(h.ok()) << h.status().ToString();
    harness_ = std::move(h).value();
    ASSERT_TRUE(harness_->RunFor(2000).ok());
    const auto boot = Bytes();
    ASSERT_EQ(boot.size(), 2u);
    EXPECT_EQ(boot[0], 'R');
    EXPECT_EQ(boot[1], 0x01);  // PORF: power-on reset cause
  }

  std::vector<std::uint8_t> Bytes() {
    std::vector<std::uint8_t> out;
    for (const TimedByte& b : harness_->TakeFromFirmware()) out.push_back(b.byte);
    return out;
  }

  std::vector<std::uint8_t> Ask(std::vector<std::uint8_t> command, core::DurationUs run_us = 3000) {
    harness_->SendToFirmware(command);
    EXPECT_TRUE(harness_->RunFor(run_us).ok());
    return Bytes();
  }

  std::unique_ptr<SimavrHarness> harness_;
};

TEST_F(HarnessTest, LinkRoundTripIsPacedAtTheBaudRate) {
  const core::TimeUs sent_at = harness_->now_us();
  harness_->SendToFirmware(std::vector<std::uint8_t>{'E', 41});
  ASSERT_TRUE(harness_->RunFor(1000).ok());
  const auto out = harness_->TakeFromFirmware();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].byte, 42);
  // Two bytes in at 500 kbaud (20 us each, plus one byte time in the receiver): >= 40 us.
  EXPECT_GE(out[0].time_us - sent_at, 40);
  EXPECT_LT(out[0].time_us - sent_at, 200);
  EXPECT_EQ(harness_->counters().host_bytes_sent, 2);
}

TEST_F(HarnessTest, AdcSeesTheVoltagesSet) {
  harness_->SetAdcMillivolts(3, 2500);
  auto v = Ask({'A', 3});
  ASSERT_EQ(v.size(), 2u);
  EXPECT_NEAR(v[0] | (v[1] << 8), 511, 1);  // 2.5 V of 5 V on 10 bits
  harness_->SetIrRangeM(1, 0.10);
  v = Ask({'A', 1});
  ASSERT_EQ(v.size(), 2u);
  const double volts = (v[0] | (v[1] << 8)) * 5.0 / 1023.0;
  EXPECT_NEAR(volts, SimavrHarness::IrVoltage(0.10), 0.01);
  EXPECT_NEAR(12.08 * std::pow(volts, -1.058), 10.0, 0.1);  // back to cm by the same fit
}

TEST_F(HarnessTest, BumpPinFollowsTheSwitch) {
  EXPECT_EQ(Ask({'B'}), std::vector<std::uint8_t>{1});
  harness_->SetBumpPressed(true);
  EXPECT_EQ(Ask({'B'}), std::vector<std::uint8_t>{0});
  harness_->SetBumpPressed(false);
  EXPECT_EQ(Ask({'B'}), std::vector<std::uint8_t>{1});
}

TEST_F(HarnessTest, MotorPinsReadBackAsDutyAndDirection) {
  EXPECT_EQ(harness_->motor().signed_duty_permille(), 0);
  EXPECT_EQ(Ask({'P', 51, 1}), std::vector<std::uint8_t>{'p'});
  MotorOutput m = harness_->motor();
  EXPECT_TRUE(m.pwm_enabled);
  EXPECT_TRUE(m.in1);
  EXPECT_FALSE(m.in2);
  EXPECT_EQ(m.signed_duty_permille(), 200);  // 51 / 255
  EXPECT_EQ(Ask({'P', 255, 2}), std::vector<std::uint8_t>{'p'});
  EXPECT_EQ(harness_->motor().signed_duty_permille(), -1000);
  EXPECT_EQ(Ask({'P', 100, 3}), std::vector<std::uint8_t>{'p'});
  EXPECT_TRUE(harness_->motor().braking());
  EXPECT_EQ(harness_->motor().signed_duty_permille(), 0);
  // The trace recorded each change with its time.
  const auto& trace = harness_->motor_trace();
  ASSERT_GE(trace.size(), 4u);
  EXPECT_EQ(trace.back().output, harness_->motor());
  for (std::size_t i = 1; i < trace.size(); ++i) EXPECT_GT(trace[i].time_us, trace[i - 1].time_us);
}

TEST_F(HarnessTest, ImuAnswersOnTwi) {
  EXPECT_EQ(Ask({'W'}), (std::vector<std::uint8_t>{0x18, 0x71}));
  ImuTruth truth;
  truth.accel_g[0] = 0.5;
  truth.accel_g[1] = -0.25;
  truth.accel_g[2] = 1.0;
  harness_->imu().set_truth(truth);
  const auto a = Ask({'G'});
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a[0], 0x18);
  const auto be = [&a](std::size_t i) {
    return static_cast<std::int16_t>((a[1 + 2 * i] << 8) | a[2 + 2 * i]);
  };
  EXPECT_EQ(be(0), 4096);  // 0.5 g at +-4 g (8192 LSB/g)
  EXPECT_EQ(be(1), -2048);
  EXPECT_EQ(be(2), 8192);
  // Both libsimavr 1.6 TWI quirks were met and corrected (SLA+W status, TWINT left set).
  EXPECT_GT(harness_->counters().twi_status_fixes, 0);
  EXPECT_GT(harness_->counters().twi_twint_clears, 0);
}

TEST_F(HarnessTest, MagnetometerOnlyInBypassAndInItsOwnAxes) {
  const auto k = Ask({'K'});
  ASSERT_EQ(k.size(), 3u);
  EXPECT_EQ(k[0], 0x20);  // SLA+W not acknowledged: bypass off
  EXPECT_EQ(k[1], 0x18);
  EXPECT_EQ(k[2], 0x48);
  ASSERT_TRUE(harness_->RunFor(20000).ok());  // 100 Hz mode: a sample is ready
  const auto d = Ask({'k'});
  ASSERT_EQ(d.size(), 9u);
  EXPECT_EQ(d[1] & 1, 1);  // DRDY
  const auto le = [&d](std::size_t i) {
    return static_cast<std::int16_t>(d[2 + 2 * i] | (d[3 + 2 * i] << 8));
  };
  // Body field (20, 0, -40) uT -> AK8963 axes (0, 20, 40) at 0.15 uT/LSB.
  EXPECT_EQ(le(0), 0);
  EXPECT_EQ(le(1), 133);
  EXPECT_EQ(le(2), 267);
  EXPECT_EQ(d[8] & 0x10, 0x10);  // ST2.BITM: 16-bit output
}

TEST_F(HarnessTest, ServoAnswersOnlyAfterTheBusTurnsAround) {
  const auto ping = Ask({'D'}, 5000);
  ASSERT_EQ(ping.size(), 7u);
  EXPECT_EQ(ping, (std::vector<std::uint8_t>{0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC, 6}));
  const auto write = Ask({'S'}, 5000);
  ASSERT_EQ(write.size(), 7u);
  EXPECT_EQ(write[4], 0x00);
  EXPECT_EQ(harness_->servo().goal_position_ticks(), 800);
  ASSERT_EQ(harness_->servo().goal_writes().size(), 1u);
  EXPECT_EQ(harness_->counters().servo_bytes_unheard, 0);
  EXPECT_EQ(harness_->counters().servo_reply_bytes_lost, 0);
}

TEST_F(HarnessTest, ResetRestartsTheFirmwareWithExternalCause) {
  harness_->Reset();
  ASSERT_TRUE(harness_->RunFor(2000).ok());
  EXPECT_EQ(Bytes(), (std::vector<std::uint8_t>{'R', 0x02}));  // EXTRF
  EXPECT_EQ(Ask({'B'}), std::vector<std::uint8_t>{1});         // inputs re-applied
  EXPECT_EQ(harness_->counters().resets, 1);
}

TEST_F(HarnessTest, HungFirmwareStillAdvancesSimulatedTime) {
  harness_->SendToFirmware(std::vector<std::uint8_t>{'H'});
  const core::TimeUs t0 = harness_->now_us();
  ASSERT_TRUE(harness_->RunFor(50000).ok());
  EXPECT_GE(harness_->now_us(), t0 + 50000);
  EXPECT_LT(harness_->now_us(), t0 + 50010);
}

TEST(HarnessCreate, MissingElfIsAReadableError) {
  HarnessOptions options;
  options.firmware_elf = "/nonexistent/firmware.elf";
  const auto h = SimavrHarness::Create(options);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.status().ToString().find("/nonexistent/firmware.elf"), std::string::npos);
  options.firmware_elf.clear();
  EXPECT_FALSE(SimavrHarness::Create(options).ok());
}

}  // namespace
}  // namespace autopilot::hil
