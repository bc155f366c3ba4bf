#include "autopilot/sim/mega_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::sim {
namespace {

struct Rig {
  MegaModel mega{MegaModelOptions{}, 42};
  drivers::LinkDecoder host;
  std::vector<drivers::LinkMessage> received;
  std::uint16_t seq = 0;
  core::TimeUs now = 0;

  void Send(const auto& message) {
    mega.ReceiveFromHost(drivers::EncodeLinkFrame(message, seq++), now);
  }
  VehicleCommand Step(const VehicleState& truth = {}, const MegaSensorInputs& in = {}) {
    std::vector<std::uint8_t> bytes;
    const VehicleCommand c = mega.Step(now, truth, in, &bytes);
    host.Feed(bytes, now, &received);
    now += 10'000;
    return c;
  }
  const link::Telemetry& LastTelemetry() const {
    for (auto it = received.rbegin(); it != received.rend(); ++it) {
      if (const auto* t = std::get_if<link::Telemetry>(&it->payload)) return *t;
    }
    static const link::Telemetry none{};
    return none;
  }
};

TEST(MegaModelTest, BootsDisarmedSaysHelloAndSendsTelemetryAt100Hz) {
  Rig r;
  for (int i = 0; i < 100; ++i) EXPECT_EQ(r.Step().speed_mps, 0.0);
  ASSERT_FALSE(r.received.empty());
  EXPECT_TRUE(std::holds_alternative<link::Hello>(r.received.front().payload));
  EXPECT_EQ(r.received.size(), 101u);  // hello + one telemetry frame per 10 ms step
  EXPECT_EQ(r.LastTelemetry().state, link::kDisarmed);
  EXPECT_EQ(r.host.counters().seq_gaps, 0);
}

TEST(MegaModelTest, ArmedFollowsCommandsAndFailsSafeWithinTheTimeout) {
  Rig r;
  r.Step();
  r.Send(link::DriveCommand{800, 100, link::kDriveArm});
  const VehicleCommand c = r.Step();
  EXPECT_DOUBLE_EQ(c.speed_mps, 0.8);
  EXPECT_DOUBLE_EQ(c.steering_rad, 0.1);
  EXPECT_EQ(r.LastTelemetry().state, link::kArmed);
  EXPECT_EQ(r.LastTelemetry().motor_duty_permille, 533);
  // The host goes quiet: the motor stops once 200 ms have passed since the last command.
  const core::TimeUs last = r.now - 10'000;
  core::TimeUs stopped_at = -1;
  for (int i = 0; i < 40 && stopped_at < 0; ++i) {
    const core::TimeUs t = r.now;
    if (r.Step().speed_mps == 0.0) stopped_at = t;
  }
  ASSERT_GE(stopped_at, 0);
  EXPECT_GT(stopped_at - last, 200'000);
  EXPECT_LE(stopped_at - last, 210'000);
  EXPECT_EQ(r.LastTelemetry().state, link::kFailsafe);
  EXPECT_TRUE(r.LastTelemetry().faults & link::kFaultLinkTimeout);
  // A fresh armed command resumes.
  r.Send(link::DriveCommand{500, 0, link::kDriveArm});
  EXPECT_DOUBLE_EQ(r.Step().speed_mps, 0.5);
}

TEST(MegaModelTest, BumpLatchesAStopThatClearsOnlyWhenAskedAndGone) {
  Rig r;
  r.Step();
  r.Send(link::DriveCommand{800, 0, link::kDriveArm});
  MegaSensorInputs bumped;
  bumped.bump = true;
  EXPECT_EQ(r.Step({}, bumped).speed_mps, 0.0);
  EXPECT_EQ(r.LastTelemetry().state, link::kStopLatched);
  r.Send(link::DriveCommand{800, 0, link::kDriveArm});  // the host cannot drive through it
  EXPECT_EQ(r.Step({}, bumped).speed_mps, 0.0);
  r.Send(link::ClearLatch{link::kFaultBump});  // still pressed: latches again
  EXPECT_EQ(r.Step({}, bumped).speed_mps, 0.0);
  EXPECT_EQ(r.LastTelemetry().state, link::kStopLatched);
  EXPECT_EQ(r.Step().speed_mps, 0.0);  // released: still latched until the host clears
  EXPECT_EQ(r.LastTelemetry().state, link::kStopLatched);
  r.Send(link::ClearLatch{link::kFaultBump});  // released and cleared: disarmed, not driving
  r.Send(link::DriveCommand{800, 0, 0});
  EXPECT_EQ(r.Step().speed_mps, 0.0);
  EXPECT_EQ(r.LastTelemetry().state, link::kDisarmed);
  r.Send(link::DriveCommand{800, 0, link::kDriveArm});
  EXPECT_DOUBLE_EQ(r.Step().speed_mps, 0.8);
}

TEST(MegaModelTest, IrStopsOnlyWhenMovingTowardsTheObstacle) {
  Rig r;
  r.Step();
  MegaSensorInputs near;
  near.ir_range_m[1] = 0.08;
  r.Send(link::DriveCommand{-300, 0, link::kDriveArm});  // reversing away from it
  EXPECT_DOUBLE_EQ(r.Step({}, near).speed_mps, -0.3);
  r.Send(link::DriveCommand{300, 0, link::kDriveArm});
  EXPECT_EQ(r.Step({}, near).speed_mps, 0.0);
  EXPECT_EQ(r.LastTelemetry().state, link::kStopLatched);
  EXPECT_TRUE(r.LastTelemetry().faults & link::kFaultIrCentre);
}

TEST(MegaModelTest, ImuReadsGravityYawRateAndHeading) {
  Rig r;
  VehicleState turning;
  turning.yaw_rate_radps = 0.5;
  turning.yaw_rad = 0.7;
  double gz = 0, az = 0, mx = 0, my = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    r.Step(turning);
    const auto& t = r.LastTelemetry();
    gz += t.gyro_raw[2] / link::kGyroLsbPerDps;
    az += t.accel_raw[2] / link::kAccelLsbPerG;
    mx += t.mag_raw[0] * link::kMagUtPerLsb;
    my += t.mag_raw[1] * link::kMagUtPerLsb;
  }
  const double bias = r.mega.gyro_bias_z_dps();
  EXPECT_NEAR(gz / n, 0.5 * 180 / M_PI + bias, 0.05);
  EXPECT_NEAR(az / n, 1.0, 0.045);  // within the accelerometer's initial bias
  // Heading from the hard-iron-corrected field: yaw of the body in ENU.
  const ImuModelOptions o;
  const double bx = mx / n - o.mag_hard_iron_ut[0];
  const double by = my / n - o.mag_hard_iron_ut[1];
  const double heading_of_north_in_body = std::atan2(by, bx);  // north seen from the body
  const double yaw =
      std::atan2(o.earth_field_north_ut, o.earth_field_east_ut) - heading_of_north_in_body;
  EXPECT_NEAR(std::remainder(yaw - 0.7, 2 * M_PI), 0.0, 0.02);
}

TEST(MegaModelTest, IrCurveRoundTripsAndFoldsBackBelowFourCentimetres) {
  for (double d = 0.04; d <= 0.30; d += 0.01) {
    EXPECT_NEAR(MegaModel::IrRangeFromVoltage(MegaModel::IrVoltage(d)), d, 1e-9);
  }
  // 2 cm gives the same voltage as a distance farther than 4 cm: the sensor's blind spot.
  EXPECT_GT(MegaModel::IrRangeFromVoltage(MegaModel::IrVoltage(0.02)), 0.04);
  Rig r;
  MegaSensorInputs in;
  in.ir_range_m[0] = 0.20;
  in.ir_range_m[2] = 0.50;  // beyond 30 cm: nothing in range
  double sum = 0;
  for (int i = 0; i < 200; ++i) {
    r.Step({}, in);
    sum += r.LastTelemetry().ir_mm[0];
    EXPECT_EQ(r.LastTelemetry().ir_mm[2], 0);
  }
  EXPECT_NEAR(sum / 200, 200.0, 5.0);
}

TEST(MegaModelTest, AFrozenImuRepeatsItsCountsForTheWindow) {
  MegaModelOptions o;
  o.imu_freeze_from_s = 0.5;
  o.imu_freeze_for_s = 0.3;
  Rig r;
  r.mega = MegaModel(o, 42);
  std::vector<std::int16_t> gz;
  for (int i = 0; i < 100; ++i) {
    r.Step();
    gz.push_back(r.LastTelemetry().gyro_raw[2]);
  }
  // Steps 50..79 repeat step 49's counts exactly; outside the window the noise moves them.
  for (int i = 50; i < 80; ++i) EXPECT_EQ(gz[static_cast<std::size_t>(i)], gz[49]) << i;
  int changes = 0;
  for (int i = 81; i < 100; ++i)
    changes += gz[static_cast<std::size_t>(i)] != gz[static_cast<std::size_t>(i) - 1];
  EXPECT_GT(changes, 10);
}

TEST(MegaModelTest, GarbageFromTheHostIsCountedAndIgnored) {
  Rig r;
  const std::uint8_t junk[] = {0x12, 0x00, 0x55, 0x99, 0x03, 0x00, 0xff, 0x00};
  r.mega.ReceiveFromHost(junk, 0);
  r.Step();
  EXPECT_GT(r.mega.rx_counters().bad_cobs + r.mega.rx_counters().bad_crc +
                r.mega.rx_counters().bad_length,
            0);
  EXPECT_EQ(r.LastTelemetry().state, link::kDisarmed);
}

}  // namespace
}  // namespace autopilot::sim
