#include "autopilot/control/drive_gate.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::control {
namespace {

DriveInput Fresh(core::TimeUs t, bool allowed, float speed = 0.0f, float steer = 0.0f) {
  DriveInput in;
  in.present = true;
  in.valid = true;
  in.publish_time_us = t;
  in.allowed = allowed;
  in.speed_mps = speed;
  in.steering_rad = steer;
  return in;
}

TEST(DriveGateTest, PassesAFreshAllowedCommandClamped) {
  const DriveGateOptions o;
  const DriveDecision d =
      Decide(o, Fresh(1'000'000, true, 3.0f, -0.9f), Fresh(1'000'000, true), 1'010'000, false);
  EXPECT_TRUE(d.enabled);
  EXPECT_FLOAT_EQ(d.speed_mps, 1.5f);
  EXPECT_FLOAT_EQ(d.steering_rad, -0.45f);
  EXPECT_EQ(d.reason, "");
}

TEST(DriveGateTest, CommandsZeroAndSaysWhy) {
  const DriveGateOptions o;
  const core::TimeUs now = 2'000'000;
  const DriveInput cmd = Fresh(now, true, 1.0f, 0.1f);
  struct Case {
    DriveInput command, safety;
    bool stopped;
    std::string reason;
  };
  DriveInput invalid_safety = Fresh(now, true);
  invalid_safety.valid = false;
  DriveInput vetoed = Fresh(now, false);
  vetoed.reason = "bump";
  const std::vector<Case> cases = {
      {cmd, DriveInput{}, false, "safety verdict never received"},
      {cmd, invalid_safety, false, "safety verdict invalid"},
      {cmd, Fresh(now - 60'000, true), false, "safety verdict stale (0.06 s old)"},
      {cmd, vetoed, false, "safety: bump"},
      {DriveInput{}, Fresh(now, true), false, "control command never received"},
      {Fresh(now - 200'000, true, 1.0f), Fresh(now, true), false,
       "control command stale (0.20 s old)"},
      {Fresh(now, false, 1.0f), Fresh(now, true), false, "controller: drive disabled"},
      {cmd, Fresh(now, true), true, "stopped"},
      {Fresh(now, true, std::nanf(""), 0.1f), Fresh(now, true), false,
       "control command not finite"},
      {Fresh(now, true, 0.5f, -INFINITY), Fresh(now, true), false, "control command not finite"},
  };
  for (const Case& c : cases) {
    const DriveDecision d = Decide(o, c.command, c.safety, now, c.stopped);
    EXPECT_FALSE(d.enabled) << c.reason;
    EXPECT_EQ(d.speed_mps, 0.0f) << c.reason;
    EXPECT_EQ(d.steering_rad, 0.0f) << c.reason;
    EXPECT_EQ(d.reason, c.reason);
  }
}

TEST(DriveGateTest, ClampsToTheSupervisorsSpeedLimit) {
  DriveInput creep = Fresh(1'000'000, true);
  creep.speed_limit_mps = 0.3f;
  const DriveDecision d =
      Decide(DriveGateOptions{}, Fresh(1'000'000, true, -1.0f), creep, 1'000'000, false);
  EXPECT_TRUE(d.enabled);
  EXPECT_FLOAT_EQ(d.speed_mps, -0.3f);
}

TEST(DriveGateTest, OptionsValidate) {
  DriveGateOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.command_timeout_s = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_speed_mps = 10;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::control
