// The real Mega firmware ELF in simavr, driven through the host's LinkDecoder/EncodeLinkFrame:
// boot, drive, failsafe, latched stops, damaged frames, reset and loop rate, all in simulated
// time. Skips (does not fail) when the ELF was not built (no avr-gcc).
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "autopilot/drivers/link.hpp"
#include "simavr_harness.h"

namespace autopilot::hil {
namespace {

constexpr std::uint16_t kServoCentre = 2048;
constexpr std::uint16_t kServoLeft = 2348;   // at +400 mrad
constexpr std::uint16_t kServoRight = 1748;  // at -400 mrad

class FirmwareHil : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string elf = AUTOPILOT_FIRMWARE_ELF_PATH;
    if (elf.empty() || !std::filesystem::exists(elf)) {
      GTEST_SKIP() << "firmware ELF not built (avr-gcc missing?): '" << elf << "'";
    }
    HarnessOptions options;
    options.firmware_elf = elf;
    auto h = SimavrHarness::Create(options);
    ASSERT_TRUE(h.ok()) << h.status().ToString();
    sim_ = std::move(h).value();
  }

  // Runs `duration_us`, decoding every firmware frame into hello_/telemetry_.
  void Run(core::DurationUs duration_us) {
    ASSERT_TRUE(sim_->RunFor(duration_us).ok());
    Drain();
  }
  void Drain() {
    std::vector<drivers::LinkMessage> out;
    for (const TimedByte& b : sim_->TakeFromFirmware()) {
      decoder_.Feed(std::span<const std::uint8_t>(&b.byte, 1), b.time_us, &out);
    }
    for (const auto& m : out) {
      if (const auto* hello = std::get_if<link::Hello>(&m.payload)) {
        hellos_.push_back(*hello);
      } else if (const auto* t = std::get_if<link::Telemetry>(&m.payload)) {
        telemetry_.push_back(*t);
        telemetry_time_us_.push_back(m.receive_time_us);
      }
    }
  }
  template <class Message>
  void Send(const Message& m) {
    const auto frame = drivers::EncodeLinkFrame(m, seq_++);
    sim_->SendToFirmware(frame);
  }
  void Drive(std::int16_t speed_mmps, std::int16_t steering_mrad, bool arm = true) {
    Send(link::DriveCommand{speed_mmps, steering_mrad,
                            static_cast<std::uint8_t>(arm ? link::kDriveArm : 0)});
  }
  // Sends drive commands every 20 ms (50 Hz, like the controller) for `duration_us`.
  void DriveFor(core::DurationUs duration_us, std::int16_t speed_mmps, std::int16_t steering_mrad) {
    for (core::DurationUs t = 0; t < duration_us; t += 20000) {
      Drive(speed_mmps, steering_mrad);
      Run(20000);
    }
  }
  void Calibrate() {
    Send(link::SetCalibration{kServoCentre, kServoLeft, kServoRight, 400, -400});
    Run(20000);
  }
  const link::Telemetry& Last() const { return telemetry_.back(); }

  std::unique_ptr<SimavrHarness> sim_;
  drivers::LinkDecoder decoder_;
  std::uint16_t seq_ = 1;
  std::vector<link::Hello> hellos_;
  std::vector<link::Telemetry> telemetry_;
  std::vector<core::TimeUs> telemetry_time_us_;
};

TEST_F(FirmwareHil, BootSaysHelloThenTelemetryAt100HzDisarmed) {
  Run(1000000);
  ASSERT_EQ(hellos_.size(), 1u);
  EXPECT_EQ(hellos_[0].protocol_version, link::kProtocolVersion);
  ASSERT_GE(telemetry_.size(), 90u);
  // 100 Hz: mean period over the last second within 1 %.
  const double period_us = static_cast<double>(telemetry_time_us_.back() - telemetry_time_us_[10]) /
                           static_cast<double>(telemetry_time_us_.size() - 11);
  EXPECT_NEAR(period_us, 10000.0, 100.0);
  EXPECT_EQ(Last().state, link::kDisarmed);
  EXPECT_EQ(Last().motor_duty_permille, 0);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  EXPECT_EQ(decoder_.counters().bad_crc + decoder_.counters().bad_cobs, 0);
  // The battery voltages the harness set (25 V main, 12 V aux) through the dividers.
  EXPECT_NEAR(Last().battery_main_mv, 25000, 200);
  EXPECT_NEAR(Last().battery_aux_mv, 12000, 100);
}

TEST_F(FirmwareHil, ImuReadsTheModelsOneG) {
  Run(1000000);
  // The IMU model's 1 g on z at the firmware's +-4 g range; the IMU fault is clear.
  EXPECT_NEAR(Last().accel_raw[2], 8192, 2);
  EXPECT_EQ(Last().faults & link::kFaultImu, 0);
}

TEST_F(FirmwareHil, DriveCommandSetsServoGoal) {
  Run(300000);
  Calibrate();
  DriveFor(600000, 750, 200);
  EXPECT_NEAR(sim_->servo().goal_position_ticks(), kServoCentre + 150, 1);
  EXPECT_TRUE(sim_->servo().torque_enabled());
  DriveFor(600000, -375, -400);
  EXPECT_NEAR(sim_->servo().goal_position_ticks(), kServoRight, 1);
  Run(400000);  // silence: the failsafe centres the steering
  EXPECT_EQ(sim_->servo().goal_position_ticks(), kServoCentre);
}

TEST_F(FirmwareHil, DriveCommandSetsDutyAndDirection) {
  Run(300000);
  Calibrate();
  // 750 mm/s of 1500 mm/s full scale = 500 permille forward; 200 mrad left = half of 400.
  DriveFor(600000, 750, 200);
  EXPECT_EQ(Last().state, link::kArmed);
  const MotorOutput m = sim_->motor();
  EXPECT_TRUE(m.in1);
  EXPECT_FALSE(m.in2);
  EXPECT_NEAR(m.signed_duty_permille(), 500, 5);
  EXPECT_NEAR(Last().motor_duty_permille, 500, 5);
  // Reverse.
  DriveFor(600000, -375, -400);
  EXPECT_FALSE(sim_->motor().in1);
  EXPECT_TRUE(sim_->motor().in2);
  EXPECT_NEAR(sim_->motor().signed_duty_permille(), -250, 5);
}

TEST_F(FirmwareHil, SilenceStopsTheMotorWithin200msAndCentresSteering) {
  Run(300000);
  Calibrate();
  DriveFor(600000, 750, 300);
  ASSERT_GT(sim_->motor().signed_duty_permille(), 400);
  // The last command's last byte reaches the firmware one byte time (10 bits at the link rate)
  // per byte after the frame starts on the wire; the timeout counts from that byte.
  const auto last = drivers::EncodeLinkFrame(
      link::DriveCommand{750, 300, static_cast<std::uint8_t>(link::kDriveArm)}, seq_++);
  const core::TimeUs start_us = sim_->now_us();
  sim_->SendToFirmware(last);
  const core::TimeUs last_byte_us =
      start_us + static_cast<core::TimeUs>(last.size()) * 10 * 1000000 / HarnessOptions{}.link_baud;
  Run(400000);
  const auto& trace = sim_->motor_trace();
  std::optional<core::TimeUs> stop_us;
  for (const MotorSample& s : trace) {
    if (s.time_us > last_byte_us && s.output.signed_duty_permille() == 0 && !stop_us) {
      stop_us = s.time_us;
    }
  }
  ASSERT_TRUE(stop_us.has_value());
  const core::DurationUs latency_us = *stop_us - last_byte_us;
  std::printf("failsafe: motor off %.2f ms after the last frame's last byte\n",
              static_cast<double>(latency_us) * 1e-3);
  // The check trips the firmware's actuation margin (2 ms) before the 200 ms timeout, so the
  // motor is off by 200 ms whatever the loop is doing (the longest step between two checks is
  // one Control, ~1.6 ms in simavr): within 200 ms of the last byte, and not much before.
  EXPECT_GE(latency_us, 197000);
  EXPECT_LE(latency_us, 200000);
  EXPECT_EQ(Last().state, link::kFailsafe);
  EXPECT_NE(Last().faults & link::kFaultLinkTimeout, 0);
}

TEST_F(FirmwareHil, BumpLatchesAStopThatClearsOnlyWhenAskedAndReleased) {
  Run(300000);
  DriveFor(400000, 600, 0);
  ASSERT_GT(sim_->motor().signed_duty_permille(), 0);
  sim_->SetBumpPressed(true);
  DriveFor(100000, 600, 0);
  EXPECT_EQ(Last().state, link::kStopLatched);
  EXPECT_NE(Last().faults & link::kFaultBump, 0);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  // Clearing while still pressed does nothing; releasing alone does nothing either.
  Send(link::ClearLatch{link::kFaultBump});
  DriveFor(100000, 600, 0);
  EXPECT_EQ(Last().state, link::kStopLatched);
  sim_->SetBumpPressed(false);
  DriveFor(100000, 600, 0);
  EXPECT_EQ(Last().state, link::kStopLatched);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  // Released and asked: disarmed, then the next armed command drives again.
  Send(link::ClearLatch{link::kFaultBump});
  Run(30000);
  EXPECT_NE(Last().state, link::kStopLatched);
  EXPECT_EQ(Last().faults & link::kFaultBump, 0);
  DriveFor(400000, 600, 0);
  EXPECT_EQ(Last().state, link::kArmed);
  EXPECT_GT(sim_->motor().signed_duty_permille(), 0);
}

TEST_F(FirmwareHil, IrAlarmLatchesOnlyWhenDrivingTowardsIt) {
  Run(300000);
  sim_->SetIrRangeM(1, 0.08);  // 80 mm < the 120 mm threshold, centre sensor
  DriveFor(200000, -300, 0);   // reversing away from it: no latch
  EXPECT_EQ(Last().state, link::kArmed);
  EXPECT_NEAR(Last().ir_mm[1], 80, 8);
  DriveFor(200000, 300, 0);  // towards it
  EXPECT_EQ(Last().state, link::kStopLatched);
  EXPECT_NE(Last().faults & link::kFaultIrCentre, 0);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  Send(link::ClearLatch{link::kFaultIrCentre});  // still near: stays latched
  DriveFor(100000, 300, 0);
  EXPECT_EQ(Last().state, link::kStopLatched);
  sim_->SetIrRangeM(1, -1);
  Send(link::ClearLatch{link::kFaultIrCentre});
  Run(30000);
  EXPECT_EQ(Last().faults & link::kFaultIrCentre, 0);
  EXPECT_NE(Last().state, link::kStopLatched);
}

TEST_F(FirmwareHil, DamagedAndReplayedFramesAreRejectedAndCounted) {
  Run(300000);
  auto good = drivers::EncodeLinkFrame(link::DriveCommand{500, 0, link::kDriveArm}, seq_++);
  sim_->SendToFirmware(good);
  Run(50000);
  const std::uint16_t bad_before = Last().rx_bad_frames;
  ASSERT_EQ(Last().state, link::kArmed);
  // Corrupted: one body byte flipped (CRC fails).
  auto corrupt = drivers::EncodeLinkFrame(link::DriveCommand{1500, 0, link::kDriveArm}, seq_++);
  corrupt[3] ^= 0x40;
  sim_->SendToFirmware(corrupt);
  // Truncated: the delimiter after half a frame.
  auto truncated = drivers::EncodeLinkFrame(link::DriveCommand{1500, 0, link::kDriveArm}, seq_++);
  truncated.resize(truncated.size() / 2);
  truncated.push_back(0);
  sim_->SendToFirmware(truncated);
  // Replayed: the good frame again, same seq.
  sim_->SendToFirmware(good);
  Run(50000);
  EXPECT_EQ(Last().rx_bad_frames - bad_before, 3);
  EXPECT_EQ(Last().last_command_seq, static_cast<std::uint16_t>(seq_ - 3));  // the good one
  // Still ramping (10 permille per 5 ms tick) towards 333 (500 of 1500 mm/s), never to 1000.
  EXPECT_GT(Last().motor_duty_permille, 0);
  EXPECT_LE(Last().motor_duty_permille, 340);
}

TEST_F(FirmwareHil, AfterResetTheHostResyncsAndStaysDisarmedUntilArmed) {
  Run(300000);
  DriveFor(400000, 600, 0);
  ASSERT_EQ(Last().state, link::kArmed);
  sim_->Reset();
  const std::size_t hellos_before = hellos_.size();
  Run(300000);
  ASSERT_EQ(hellos_.size(), hellos_before + 1);
  EXPECT_EQ(hellos_.back().reset_cause & 0x02, 0x02);  // EXTRF
  EXPECT_EQ(Last().state, link::kDisarmed);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  // Commands without the arm flag keep it disarmed; the host's seq continues (no restart).
  for (int i = 0; i < 10; ++i) {
    Drive(600, 0, /*arm=*/false);
    Run(20000);
  }
  EXPECT_EQ(Last().state, link::kDisarmed);
  EXPECT_EQ(sim_->motor().signed_duty_permille(), 0);
  DriveFor(400000, 600, 0);
  EXPECT_EQ(Last().state, link::kArmed);
  EXPECT_GT(sim_->motor().signed_duty_permille(), 0);
}

TEST_F(FirmwareHil, LoopKeepsItsRateWithServoAndImuTraffic) {
  Run(300000);
  const auto imu_before = sim_->imu().counters().transactions;
  const auto servo_before = sim_->servo().counters().packets_for_me;
  DriveFor(1000000, 600, 100);
  const auto imu_per_s = sim_->imu().counters().transactions - imu_before;
  const auto servo_per_s = sim_->servo().counters().packets_for_me - servo_before;
  std::uint16_t worst_us = 0;
  for (std::size_t i = telemetry_.size() - 90; i < telemetry_.size(); ++i) {
    worst_us = std::max(worst_us, telemetry_[i].loop_time_max_us);
  }
  std::printf("loop: worst %u us of 5000; %lld IMU and %lld servo transactions/s; overruns %u\n",
              worst_us, static_cast<long long>(imu_per_s), static_cast<long long>(servo_per_s),
              Last().loop_overruns);
  EXPECT_GE(imu_per_s, 190);    // the IMU is read every 200 Hz tick
  EXPECT_GE(servo_per_s, 190);  // a goal write (and a read) every tick
  EXPECT_GT(worst_us, 0);
  EXPECT_LT(worst_us, 5000);
  EXPECT_EQ(Last().loop_overruns, 0);
  EXPECT_EQ(Last().faults & (link::kFaultImu | link::kFaultServo), 0);
  EXPECT_EQ(sim_->counters().servo_reply_bytes_lost, 0);
}

}  // namespace
}  // namespace autopilot::hil
