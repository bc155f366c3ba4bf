#include "firmware/core/safety.h"

#include <gtest/gtest.h>

#include "firmware/core/firmware_core.h"

namespace autopilot::firmware {
namespace {

constexpr uint16_t kNoIr[3] = {0, 0, 0};

link::DriveCommand Armed(int16_t speed_mmps, int16_t steering_mrad = 0) {
  return link::DriveCommand{speed_mmps, steering_mrad, link::kDriveArm};
}

TEST(SafetyMachine, DisarmedAtResetUntilAnArmedCommand) {
  SafetyMachine s(SafetyOptions{});
  EXPECT_EQ(s.state(), link::kDisarmed);
  s.Step(1'000'000, false, kNoIr);
  EXPECT_EQ(s.state(), link::kDisarmed);  // no command yet: no failsafe, no arming
  s.OnDriveCommand(link::DriveCommand{500, 0, 0}, 1, 1'000'000);
  s.Step(1'005'000, false, kNoIr);
  EXPECT_EQ(s.state(), link::kDisarmed);
  s.OnDriveCommand(Armed(500), 2, 1'010'000);
  EXPECT_EQ(s.state(), link::kArmed);
  EXPECT_EQ(s.command().speed_mmps, 500);
  EXPECT_EQ(s.last_command_seq(), 2);
  s.OnDriveCommand(link::DriveCommand{500, 0, 0}, 3, 1'015'000);
  EXPECT_EQ(s.state(), link::kDisarmed);
}

TEST(SafetyMachine, FailsafeExactlyAtTheTimeoutAndNotBefore) {
  SafetyMachine s(SafetyOptions{});
  const uint32_t t0 = 4'000'000'000u;  // across the 32-bit wrap of the clock
  s.OnDriveCommand(Armed(800), 1, t0);
  EXPECT_FALSE(s.CheckTimeout(t0 + 197'999));
  EXPECT_EQ(s.state(), link::kArmed);
  EXPECT_TRUE(s.CheckTimeout(t0 + 198'000));
  EXPECT_EQ(s.state(), link::kFailsafe);
  EXPECT_TRUE(s.faults() & link::kFaultLinkTimeout);
  EXPECT_FALSE(s.CheckTimeout(t0 + 300'000));  // trips once
}

TEST(SafetyMachine, FailsafeNeverLatchesTheLastSpeed) {
  SafetyMachine s(SafetyOptions{});
  s.OnDriveCommand(Armed(1000, 300), 1, 0);
  s.Step(250'000, false, kNoIr);
  ASSERT_EQ(s.state(), link::kFailsafe);
  EXPECT_EQ(s.command().speed_mmps, 0);
  EXPECT_EQ(s.command().steering_mrad, 0);
  // Stays in failsafe with time: nothing resumes the old command.
  s.Step(5'000'000, false, kNoIr);
  EXPECT_EQ(s.state(), link::kFailsafe);
  // A new armed command re-arms with its own values and clears the link fault.
  s.OnDriveCommand(Armed(100), 2, 5'000'000);
  EXPECT_EQ(s.state(), link::kArmed);
  EXPECT_EQ(s.command().speed_mmps, 100);
  EXPECT_FALSE(s.faults() & link::kFaultLinkTimeout);
}

TEST(SafetyMachine, SetConfigIsClamped) {
  SafetyMachine s(SafetyOptions{});
  s.OnSetConfig(link::SetConfig{10, 5});
  EXPECT_EQ(s.options().failsafe_timeout_ms, 50);
  EXPECT_EQ(s.options().ir_stop_mm, 40);
  s.OnSetConfig(link::SetConfig{5000, 1000});
  EXPECT_EQ(s.options().failsafe_timeout_ms, 1000);
  EXPECT_EQ(s.options().ir_stop_mm, 300);
  s.OnSetConfig(link::SetConfig{500, 150});
  s.OnDriveCommand(Armed(100), 1, 0);
  // A 500 ms timeout trips the actuation margin (2 ms) early: the motor is off by 500 ms.
  EXPECT_FALSE(s.CheckTimeout(497'999));
  EXPECT_TRUE(s.CheckTimeout(498'000));
}

TEST(SafetyMachine, BumpLatchesUntilClearedAndGone) {
  SafetyMachine s(SafetyOptions{});
  s.OnDriveCommand(Armed(300), 1, 0);
  s.Step(5'000, true, kNoIr);
  EXPECT_EQ(s.state(), link::kStopLatched);
  EXPECT_TRUE(s.faults() & link::kFaultBump);
  // Commands do not leave the latch, armed or not.
  s.OnDriveCommand(Armed(300), 2, 10'000);
  EXPECT_EQ(s.state(), link::kStopLatched);
  // A clear while the bump is still pressed does nothing.
  s.OnClearLatch(link::kFaultBump);
  EXPECT_EQ(s.state(), link::kStopLatched);
  // Released but not cleared: still latched.
  s.OnDriveCommand(Armed(300), 3, 15'000);
  s.Step(20'000, false, kNoIr);
  EXPECT_EQ(s.state(), link::kStopLatched);
  // Cleared once gone: DISARMED, not back to driving.
  s.OnClearLatch(link::kFaultBump);
  EXPECT_EQ(s.state(), link::kDisarmed);
  EXPECT_FALSE(s.faults() & link::kFaultBump);
  EXPECT_EQ(s.command().speed_mmps, 0);
}

TEST(SafetyMachine, IrLatchesOnlyWhenDrivingTowardsIt) {
  SafetyMachine s(SafetyOptions{});  // ir_stop_mm 120
  const uint16_t near_centre[3] = {0, 100, 0};
  s.OnDriveCommand(Armed(-300), 1, 0);  // reversing away
  s.Step(5'000, false, near_centre);
  EXPECT_EQ(s.state(), link::kArmed);
  const uint16_t far[3] = {150, 130, 290};
  s.OnDriveCommand(Armed(300), 2, 10'000);
  s.Step(15'000, false, far);
  EXPECT_EQ(s.state(), link::kArmed);
  s.Step(20'000, false, near_centre);
  EXPECT_EQ(s.state(), link::kStopLatched);
  EXPECT_EQ(s.faults() & kLatchingFaults, link::kFaultIrCentre);
  // Still near and the last command forward: the clear is refused.
  s.OnClearLatch(link::kFaultIrCentre);
  EXPECT_EQ(s.state(), link::kStopLatched);
  // The host commands zero: the condition is gone at the next step; the clear then works.
  s.OnDriveCommand(link::DriveCommand{0, 0, 0}, 3, 25'000);
  s.Step(30'000, false, near_centre);
  s.OnClearLatch(link::kFaultIrCentre);
  EXPECT_EQ(s.state(), link::kDisarmed);
}

TEST(SafetyMachine, ClearOfOtherBitsLeavesTheLatch) {
  SafetyMachine s(SafetyOptions{});
  s.OnDriveCommand(Armed(300), 1, 0);
  s.Step(5'000, true, kNoIr);
  s.Step(10'000, false, kNoIr);
  s.OnClearLatch(link::kFaultIrLeft);
  EXPECT_EQ(s.state(), link::kStopLatched);
  s.OnClearLatch(0xff);
  EXPECT_EQ(s.state(), link::kDisarmed);
}

}  // namespace
}  // namespace autopilot::firmware
