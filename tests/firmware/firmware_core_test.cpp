#include "firmware/core/firmware_core.h"

#include <gtest/gtest.h>

#include <vector>

#include "firmware/board.h"

namespace autopilot::firmware {
namespace {

template <class M>
std::vector<uint8_t> Frame(const M& m, uint16_t seq) {
  std::vector<uint8_t> out(link::kMaxFrame);
  out.resize(link::EncodeFrame(m, seq, out.data()));
  return out;
}

template <class M>
bool DecodeOne(const uint8_t* frame, size_t n, M* m) {
  uint8_t scratch[link::kMaxPayload + link::kCrcSize];
  link::FrameView v{};
  if (n < 2 || frame[n - 1] != 0) return false;
  if (link::DecodeFrame(frame, n - 1, scratch, &v) != link::kFrameOk) return false;
  if (v.type != M::kType) return false;
  link::Reader r(v.body, v.body_size);
  return m->Decode(r);
}

class FirmwareCoreTest : public ::testing::Test {
 protected:
  FirmwareCoreTest() : core_(FirmwareOptions{}, Calibration(), 0x01) {
    in_.imu.ok = true;
    in_.adc[board::kAdcBatteryMain] = 860;
  }
  template <class M>
  void Send(const M& m, uint32_t now_us) {
    const auto f = Frame(m, seq_++);
    core_.OnLinkBytes(f.data(), f.size(), now_us);
  }
  link::Telemetry Telemetry(uint32_t now_us) {
    uint8_t frame[link::kMaxFrame];
    const size_t n = core_.BuildTelemetry(now_us, frame);
    link::Telemetry t{};
    EXPECT_TRUE(DecodeOne(frame, n, &t));
    return t;
  }
  FirmwareCore core_;
  SensorInputs in_;
  uint16_t seq_ = 1;
};

TEST_F(FirmwareCoreTest, HelloCarriesVersionAndResetCause) {
  uint8_t frame[link::kMaxFrame];
  link::Hello h{};
  ASSERT_TRUE(DecodeOne(frame, core_.BuildHello(frame), &h));
  EXPECT_EQ(h.protocol_version, link::kProtocolVersion);
  EXPECT_EQ(h.firmware_minor, 1);
  EXPECT_EQ(h.reset_cause, 0x01);
  EXPECT_EQ(core_.faults() & link::kFaultWatchdogReset, 0);
  FirmwareCore after_watchdog(FirmwareOptions{}, Calibration(), kMcusrWatchdogReset);
  EXPECT_TRUE(after_watchdog.faults() & link::kFaultWatchdogReset);
}

TEST_F(FirmwareCoreTest, DrivesWhenArmedThenFailsafeStopsAndCentres) {
  Actuation a = core_.Control(0, in_);
  EXPECT_EQ(a.motor.mode, kMotorCoast);  // disarmed at reset
  EXPECT_EQ(a.servo_goal_ticks, 2048);
  const uint32_t t_cmd = 10'000;
  Send(link::DriveCommand{1500, 200, link::kDriveArm}, t_cmd);
  uint32_t t = t_cmd;
  for (int i = 0; i < 39; ++i) {
    a = core_.Control(t, in_);
    t += 5'000;
  }
  EXPECT_EQ(core_.safety().state(), link::kArmed);
  EXPECT_EQ(a.motor.mode, kMotorForward);
  EXPECT_EQ(a.motor.duty_permille, 390);  // ramping 10 permille per tick
  EXPECT_EQ(a.servo_goal_ticks, 2048 + 150);
  EXPECT_FALSE(core_.CheckTimeout(t_cmd + 197'999));
  EXPECT_TRUE(core_.CheckTimeout(t_cmd + 198'000));
  a = core_.Control(t_cmd + 198'000, in_);
  EXPECT_EQ(a.motor.duty_permille, 0);
  EXPECT_EQ(a.motor.enable_permille, 0);
  EXPECT_EQ(a.servo_goal_ticks, 2048);
  const link::Telemetry tm = Telemetry(t_cmd + 198'000);
  EXPECT_EQ(tm.state, link::kFailsafe);
  EXPECT_TRUE(tm.faults & link::kFaultLinkTimeout);
  EXPECT_EQ(tm.motor_duty_permille, 0);
  EXPECT_EQ(tm.last_command_seq, 1);
  EXPECT_NEAR(tm.battery_main_mv, 25200, 30);
}

TEST_F(FirmwareCoreTest, ReplayedCommandDoesNotExtendTheTimeout) {
  const auto f = Frame(link::DriveCommand{500, 0, link::kDriveArm}, 40);
  core_.OnLinkBytes(f.data(), f.size(), 0);
  core_.OnLinkBytes(f.data(), f.size(), 150'000);  // the same frame again
  EXPECT_TRUE(core_.CheckTimeout(198'000));
  EXPECT_EQ(Telemetry(198'000).rx_bad_frames, 1);
}

TEST_F(FirmwareCoreTest, TimeoutCountsFromTheFramesLastByteNotFromItsHandling) {
  const auto f = Frame(link::DriveCommand{500, 0, link::kDriveArm}, seq_++);
  // Received over 200 us ending at 1'000 (the UART ISR's times), handled 3 ms later.
  std::vector<uint32_t> times(f.size());
  for (size_t i = 0; i < f.size(); ++i) {
    times[i] = static_cast<uint32_t>(1'000 - 20 * (f.size() - 1 - i));
  }
  core_.OnLinkBytes(f.data(), times.data(), f.size());
  EXPECT_EQ(core_.safety().state(), link::kArmed);
  EXPECT_FALSE(core_.CheckTimeout(999));  // a clock read before the last byte: not stale
  EXPECT_FALSE(core_.CheckTimeout(1'000 + 197'999));
  EXPECT_TRUE(core_.CheckTimeout(1'000 + 198'000));
}

TEST_F(FirmwareCoreTest, ClearLatchIsJudgedOnTheFirstReadingsAfterTheRequest) {
  constexpr uint16_t kAdcAt80mm = 302;  // 1.48 V on the SHARP curve
  in_.adc[board::kAdcIrCentre] = kAdcAt80mm;
  Send(link::DriveCommand{300, 0, link::kDriveArm}, 0);
  core_.Control(0, in_);
  ASSERT_EQ(core_.safety().state(), link::kStopLatched);
  ASSERT_TRUE(core_.faults() & link::kFaultIrCentre);
  // Still near when asked: the next tick keeps the latch, and the request is used up.
  Send(link::ClearLatch{link::kFaultIrCentre}, 2'000);
  core_.Control(5'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kStopLatched);
  in_.adc[board::kAdcIrCentre] = 0;  // gone
  core_.Control(10'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kStopLatched);
  // Asked right as it went (the last tick's readings may predate it): not judged on a tick less
  // than sensor_age_max_us after the request, then cleared on fresh readings.
  in_.adc[board::kAdcIrCentre] = kAdcAt80mm;
  core_.Control(15'000, in_);
  in_.adc[board::kAdcIrCentre] = 0;
  Send(link::ClearLatch{link::kFaultIrCentre}, 19'600);
  core_.Control(20'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kStopLatched);
  core_.Control(25'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kDisarmed);
  EXPECT_EQ(core_.faults() & link::kFaultIrCentre, 0);
}

TEST(FirmwareOptionsTest, SensorAgeIsBounded) {
  FirmwareOptions o;
  EXPECT_EQ(o.Validate(), nullptr);
  o.sensor_age_max_us = 5001;
  EXPECT_NE(o.Validate(), nullptr);
}

TEST_F(FirmwareCoreTest, BumpLatchThroughTheDebounce) {
  Send(link::DriveCommand{500, 0, link::kDriveArm}, 0);
  in_.bump_raw_pressed = true;
  core_.Control(0, in_);
  core_.Control(5'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kArmed);  // 2 samples: still bouncing
  const Actuation a = core_.Control(10'000, in_);
  EXPECT_EQ(core_.safety().state(), link::kStopLatched);
  EXPECT_EQ(a.motor.duty_permille, 0);
  link::Telemetry t = Telemetry(10'000);
  EXPECT_EQ(t.bump, 1);
  EXPECT_TRUE(t.faults & link::kFaultBump);
}

TEST_F(FirmwareCoreTest, CalibrationOverTheLink) {
  Send(link::SetCalibration{2000, 2500, 1600, 450, -430}, 0);
  EXPECT_TRUE(core_.TakeCalibrationChanged());
  EXPECT_FALSE(core_.TakeCalibrationChanged());
  EXPECT_EQ(core_.calibration().centre_ticks, 2000);
  Send(link::DriveCommand{0, 450, link::kDriveArm}, 1000);
  EXPECT_EQ(core_.Control(1000, in_).servo_goal_ticks, 2500);
  // An inconsistent calibration is rejected, counted, and the last good one stays.
  Send(link::SetCalibration{2000, 1900, 1600, 450, -430}, 2000);
  EXPECT_FALSE(core_.TakeCalibrationChanged());
  EXPECT_EQ(core_.calibration().left_ticks, 2500);
  EXPECT_EQ(Telemetry(2000).rx_bad_frames, 1);
}

TEST_F(FirmwareCoreTest, LiveFaultsAndLoopStats) {
  in_.imu.ok = false;
  in_.servo_fault = true;
  core_.Control(0, in_);
  core_.loop_stats().Record(900, 0);
  core_.loop_stats().Record(1200, 2);
  link::Telemetry t = Telemetry(0);
  EXPECT_TRUE(t.faults & link::kFaultImu);
  EXPECT_TRUE(t.faults & link::kFaultServo);
  EXPECT_EQ(t.loop_time_max_us, 1200);
  EXPECT_EQ(t.loop_overruns, 2);
  core_.loop_stats().Record(300, 0);
  t = Telemetry(10'000);
  EXPECT_EQ(t.loop_time_max_us, 300);  // a new window per telemetry frame
  EXPECT_EQ(t.loop_overruns, 2);       // since boot
}

}  // namespace
}  // namespace autopilot::firmware
