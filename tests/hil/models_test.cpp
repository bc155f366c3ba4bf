// The servo and IMU models on their own, against the MX-28 e-manual and the MPU-9250 register
// map: packets and registers in, answers checked byte by byte.
#include <gtest/gtest.h>

#include <vector>

#include "dynamixel_model.h"
#include "mpu9250_model.h"

namespace autopilot::hil {
namespace {

std::vector<std::uint8_t> Packet(std::uint8_t id, std::uint8_t instruction,
                                 std::vector<std::uint8_t> params) {
  std::vector<std::uint8_t> p = {0xFF, 0xFF, id, static_cast<std::uint8_t>(params.size() + 2),
                                 instruction};
  for (std::uint8_t b : params) p.push_back(b);
  unsigned sum = 0;
  for (std::size_t i = 2; i < p.size(); ++i) sum += p[i];
  p.push_back(static_cast<std::uint8_t>(~sum & 0xff));
  return p;
}

std::vector<std::uint8_t> Send(Mx28Model& servo, const std::vector<std::uint8_t>& packet,
                               core::TimeUs now_us = 0) {
  std::vector<std::uint8_t> reply;
  for (std::uint8_t b : packet) servo.Receive(b, now_us, &reply);
  return reply;
}

TEST(Mx28Model, PingReadWriteAnswerStatusPackets) {
  Mx28Model servo;
  EXPECT_EQ(Send(servo, Packet(1, mx28::kPing, {})),
            (std::vector<std::uint8_t>{0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC}));
  // Read the model number (29, word): e-manual example answer FF FF 01 04 00 1D 00 DD.
  EXPECT_EQ(Send(servo, Packet(1, mx28::kRead, {0, 2})),
            (std::vector<std::uint8_t>{0xFF, 0xFF, 0x01, 0x04, 0x00, 0x1D, 0x00, 0xDD}));
  EXPECT_EQ(Send(servo, Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0x00, 0x08})).size(), 6u);
  EXPECT_EQ(servo.goal_position_ticks(), 2048);
  EXPECT_TRUE(Send(servo, Packet(2, mx28::kPing, {})).empty());           // another ID
  EXPECT_TRUE(Send(servo, Packet(0xFE, mx28::kWrite, {25, 1})).empty());  // broadcast
  EXPECT_EQ(servo.ReadByte(mx28::kLed), 1);
}

TEST(Mx28Model, RejectsBadChecksumAndOutOfRangeWrites) {
  Mx28Model servo;
  auto p = Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0x00, 0x04});
  p.back() ^= 0x55;
  auto reply = Send(servo, p);
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[4] & mx28::kErrorChecksum, mx28::kErrorChecksum);
  EXPECT_EQ(servo.goal_position_ticks(), 2048);
  EXPECT_EQ(servo.counters().checksum_errors, 1);
  reply = Send(servo, Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0x00, 0x10}));  // 4096
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[4] & mx28::kErrorRange, mx28::kErrorRange);
  EXPECT_EQ(servo.goal_position_ticks(), 2048);
  reply = Send(servo, Packet(1, mx28::kWrite, {mx28::kPresentPosition, 0, 0}));  // read-only
  EXPECT_EQ(reply[4] & mx28::kErrorRange, mx28::kErrorRange);
  reply = Send(servo, Packet(1, 0x42, {}));
  EXPECT_EQ(reply[4] & mx28::kErrorInstruction, mx28::kErrorInstruction);
}

TEST(Mx28Model, JointLimitsClampTheGoal) {
  Mx28Model servo;
  Send(servo,
       Packet(1, mx28::kWrite, {mx28::kCwAngleLimit, 0x00, 0x06, 0x00, 0x0A}));  // 1536..2560
  const auto reply = Send(servo, Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0xE8, 0x03}));
  EXPECT_EQ(reply[4] & mx28::kErrorAngleLimit, mx28::kErrorAngleLimit);
  EXPECT_EQ(servo.goal_position_ticks(), 1536);
}

TEST(Mx28Model, MovesTowardsTheGoalAtTheMovingSpeed) {
  Mx28Model servo;
  servo.Advance(0);
  Send(servo, Packet(1, mx28::kWrite, {mx28::kTorqueEnable, 1}), 0);
  // 100 units * 0.114 rpm = 11.4 rpm = 778.24 ticks/s.
  Send(servo, Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0x00, 0x0C, 100, 0}), 0);
  servo.Advance(500000);
  EXPECT_NEAR(servo.present_position_ticks(), 2048 + 389, 1);
  EXPECT_EQ(servo.ReadByte(mx28::kMoving), 1);
  servo.Advance(2000000);
  EXPECT_EQ(servo.present_position_ticks(), 3072);
  EXPECT_EQ(servo.ReadByte(mx28::kMoving), 0);
}

TEST(Mx28Model, TorqueOffHoldsNothing) {
  Mx28Model servo;
  servo.Advance(0);
  Send(servo, Packet(1, mx28::kWrite, {mx28::kGoalPosition, 0x00, 0x0C}), 0);
  servo.Advance(1000000);
  EXPECT_EQ(servo.present_position_ticks(), 2048);
}

TEST(Mx28Model, SyncWriteStatusLevelAndHardwareErrors) {
  Mx28Model servo;
  EXPECT_TRUE(Send(servo, Packet(0xFE, mx28::kSyncWrite,
                                 {mx28::kGoalPosition, 2, 1, 0x10, 0x08, 2, 0x00, 0x00}))
                  .empty());
  EXPECT_EQ(servo.goal_position_ticks(), 0x0810);
  Send(servo, Packet(1, mx28::kWrite, {mx28::kStatusReturnLevel, 1}));
  EXPECT_TRUE(Send(servo, Packet(1, mx28::kWrite, {mx28::kLed, 1})).empty());
  servo.SetTemperatureC(85);  // above the 80 C limit
  servo.SetLoad(-300);
  const auto reply = Send(servo, Packet(1, mx28::kRead, {mx28::kPresentLoad, 2}));
  ASSERT_EQ(reply.size(), 8u);
  EXPECT_EQ(reply[4], mx28::kErrorOverheating);
  EXPECT_EQ(reply[5] | (reply[6] << 8), 300 | 0x400);
}

TEST(Mx28Model, GarbageIsSkippedAndTheParserResyncs) {
  Mx28Model servo;
  std::vector<std::uint8_t> noise = {0x00, 0xFF, 0x12, 0xFF, 0xFF, 0x01, 0x00, 0x37};
  EXPECT_TRUE(Send(servo, noise).empty());
  EXPECT_EQ(Send(servo, Packet(1, mx28::kPing, {})).size(), 6u);
}

TEST(Mpu9250Model, RegistersScaleWithTheConfiguredRanges) {
  Mpu9250Model mpu;
  const auto write = [&mpu](std::uint8_t reg, std::uint8_t v) {
    mpu.Address(false, 0);
    mpu.Write(reg, 0);
    mpu.Write(v, 0);
    mpu.Stop();
  };
  const auto read16 = [&mpu](std::uint8_t reg) {
    mpu.Address(false, 0);
    mpu.Write(reg, 0);
    mpu.Address(true, 0);
    const std::uint8_t hi = mpu.Read(0);
    const std::uint8_t lo = mpu.Read(0);
    mpu.Stop();
    return static_cast<std::int16_t>((hi << 8) | lo);
  };
  mpu.Address(false, 0);
  mpu.Write(mpu9250::kWhoAmI, 0);
  mpu.Address(true, 0);
  EXPECT_EQ(mpu.Read(0), 0x71);
  ImuTruth t;
  t.gyro_dps[2] = 100.0;
  mpu.set_truth(t);
  EXPECT_EQ(read16(mpu9250::kAccelXoutH + 4), 16384);  // 1 g at the reset range +-2 g
  write(mpu9250::kAccelConfig, 1 << 3);
  write(mpu9250::kGyroConfig, 1 << 3);
  EXPECT_EQ(read16(mpu9250::kAccelXoutH + 4), 8192);
  EXPECT_EQ(read16(mpu9250::kGyroXoutH + 4), 6550);  // 65.5 LSB/(deg/s)
  EXPECT_EQ(read16(mpu9250::kTempOutH), 1335);       // (25 - 21) * 333.87
  write(mpu9250::kPwrMgmt1, 0x80);                   // H_RESET
  EXPECT_EQ(mpu.reg(mpu9250::kAccelConfig), 0);
}

TEST(Ak8963Model, NeedsBypassAndFuseRomMode) {
  Mpu9250Model mpu;
  Ak8963Options options;
  options.sensitivity_adjust[0] = 176;
  Ak8963Model ak(&mpu, options);
  EXPECT_FALSE(ak.Address(false, 0));
  mpu.Address(false, 0);
  mpu.Write(mpu9250::kIntPinCfg, 0);
  mpu.Write(0x02, 0);
  EXPECT_TRUE(ak.Address(false, 0));
  ak.Write(ak8963::kCntl1, 0);
  ak.Write(0x0F, 0);  // fuse ROM access
  ak.Address(false, 0);
  ak.Write(ak8963::kAsax, 0);
  ak.Address(true, 0);
  EXPECT_EQ(ak.Read(0), 176);
  // Single measurement, 14-bit: ready after 7.2 ms.
  ak.Address(false, 0);
  ak.Write(ak8963::kCntl1, 0);
  ak.Write(0x01, 0);
  ak.Address(false, 8000);
  ak.Write(ak8963::kSt1, 8000);
  ak.Address(true, 8000);
  EXPECT_EQ(ak.Read(8000) & 1, 1);
  const std::uint8_t lo = ak.Read(8000);
  const std::uint8_t hi = ak.Read(8000);
  // x_ak = body y = 0 uT; the y axis holds body x = 20 uT.
  EXPECT_EQ(static_cast<std::int16_t>(lo | (hi << 8)), 0);
  const std::uint8_t ylo = ak.Read(8000);
  const std::uint8_t yhi = ak.Read(8000);
  EXPECT_EQ(static_cast<std::int16_t>(ylo | (yhi << 8)), 33);  // 20 / 0.6
  EXPECT_EQ(ak.mode(), 0);                                     // back to power-down
}

}  // namespace
}  // namespace autopilot::hil
