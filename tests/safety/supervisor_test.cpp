#include "autopilot/safety/supervisor.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace autopilot::safety {
namespace {

using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr core::DurationUs kStepUs = 10'000;  // the supervisor's 100 Hz

// A robot whose every input is healthy; tests break one thing at a time.
class Rig {
 public:
  explicit Rig(const SupervisorOptions& options = {}) : sup_(Supervisor::Create(options).value()) {
    in_.inputs = {{"SCAN", 7.0, 0, true},
                  {"IMU", 100.0, 0, true},
                  {"MEGA_STATE", 100.0, 0, true},
                  {"GNSS_FIX", 5.0, 0, true},
                  {"CAMERA", 30.0, 0, true}};
    in_.firmware = {true, 1, 0, 1, 0, /*state=*/1, /*faults=*/0};
    in_.gnss = {1, 9, 0.9};
    in_.ekf = {true, 0.3, "", false};
    in_.battery_main_v = 24.0;
    in_.commanded_speed_mps = 0.5;
    in_.measured_speed_mps = 0.5;
  }

  SupervisorInputs& in() { return in_; }
  core::TimeUs now() const { return now_us_; }
  // Marks a channel silent from now on (its last publish stays where it is).
  void Silence(const std::string& name) { silent_.push_back(name); }
  void Revive(const std::string& name) { std::erase(silent_, name); }

  // One step at the current time; fresh channels are published just now.
  SupervisorVerdict Step() {
    for (InputHealth& h : in_.inputs) {
      if (std::find(silent_.begin(), silent_.end(), h.name) == silent_.end())
        h.last_publish_us = now_us_;
    }
    in_.now_us = now_us_;
    SupervisorVerdict v = sup_.Step(in_);
    in_.requests = {};
    return v;
  }
  // Steps at 100 Hz for `s` seconds; returns the last verdict.
  SupervisorVerdict Run(double s) {
    SupervisorVerdict v;
    const core::TimeUs end = now_us_ + core::FromSeconds(s);
    while (now_us_ < end) {
      now_us_ += kStepUs;
      v = Step();
    }
    return v;
  }
  SupervisorVerdict Arm() {
    in_.requests.arm = true;
    return Step();
  }
  SupervisorVerdict Resume() {
    in_.requests.resume = true;
    return Step();
  }
  Supervisor& sup() { return sup_; }

 private:
  Supervisor sup_;
  SupervisorInputs in_;
  core::TimeUs now_us_ = 1'000'000;
  std::vector<std::string> silent_;
};

TEST(SupervisorTest, HealthyAndArmedDrivesAtFullSpeed) {
  Rig rig;
  const SupervisorVerdict v = rig.Arm();
  EXPECT_TRUE(v.ready);
  EXPECT_TRUE(v.armed);
  EXPECT_TRUE(v.drive_allowed);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 1.5);
  EXPECT_EQ(v.action, Action::kNone);
  EXPECT_EQ(v.reason, "");
  EXPECT_TRUE(v.reasons.empty());
  EXPECT_FALSE(v.return_to_start);
}

TEST(SupervisorTest, StaysDisarmedUntilArmedAndDisarmIsHonoured) {
  Rig rig;
  SupervisorVerdict v = rig.Run(1.0);
  EXPECT_TRUE(v.ready);
  EXPECT_FALSE(v.drive_allowed);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 0.0);
  EXPECT_EQ(v.reason, "not armed");
  EXPECT_TRUE(rig.Arm().drive_allowed);
  rig.in().requests.disarm = true;
  v = rig.Step();
  EXPECT_FALSE(v.armed);
  EXPECT_EQ(v.reason, "not armed");
}

// An estimator with its position but no heading (no trusted magnetometer) learns the heading from
// the GNSS course once moving: the robot may arm and creep, never wait for a heading it cannot get
// at rest. Without a position it waits.
TEST(SupervisorTest, NoHeadingYetCreepsInsteadOfWaiting) {
  Rig rig;
  rig.in().ekf = {false, 0.8, "no heading yet: drive 4.0 m above 0.4 m/s with GNSS", true};
  rig.Run(2.0);
  SupervisorVerdict v = rig.Arm();
  EXPECT_TRUE(v.ready) << (v.readiness.empty() ? "" : v.readiness[0]);
  EXPECT_TRUE(v.drive_allowed);
  EXPECT_EQ(v.action, Action::kCreep);
  EXPECT_NE(v.reason.find("EKF has no heading yet"), std::string::npos) << v.reason;
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 0.3);
  rig.in().ekf = {true, 0.8, "", false};  // the heading arrives: the limit lifts
  rig.Run(1.0);
  v = rig.Step();
  EXPECT_EQ(v.action, Action::kNone);
  rig.in().ekf = {false, 1000.0, "no position yet", false};
  rig.Run(1.0);
  EXPECT_EQ(rig.Step().action, Action::kWait);
}

// Beside buildings the HDOP can stay above the limit for minutes: with the EKF converged and
// within its position limit the weak fix lets the robot arm and creep; with the EKF unsure it
// is a readiness failure as before, and no fix at all always is.
TEST(SupervisorTest, WeakGnssGeometryWithAGoodEkfCreepsInsteadOfRefusing) {
  Rig rig;
  rig.in().gnss = {1, 9, 3.4};
  rig.Run(6.0);
  SupervisorVerdict v = rig.Arm();
  EXPECT_TRUE(v.ready) << (v.readiness.empty() ? "" : v.readiness[0]);
  EXPECT_TRUE(v.drive_allowed);
  EXPECT_EQ(v.action, Action::kCreep);
  EXPECT_NE(v.reason.find("GNSS fix weak: HDOP 3.4"), std::string::npos) << v.reason;

  Rig unsure;
  unsure.in().gnss = {1, 9, 3.4};
  unsure.in().ekf = {true, 2.5, "", false};  // above the 2 m limit
  unsure.Run(6.0);
  v = unsure.Arm();
  EXPECT_FALSE(v.ready);
  EXPECT_TRUE(std::any_of(v.readiness.begin(), v.readiness.end(), [](const std::string& r) {
    return r.find("GNSS fix weak") != std::string::npos;
  }));

  Rig lost;
  lost.in().gnss = {0, 0, -1.0};
  lost.Run(6.0);
  EXPECT_FALSE(lost.Arm().ready);
}

TEST(SupervisorTest, ReadinessNamesEveryFailingCheckAndRefusesToArm) {
  Rig rig;
  rig.in().gnss = {0, 0, -1.0};
  rig.in().ekf = {};
  rig.in().battery_main_v = 21.2;
  rig.in().firmware.protocol_version = 2;
  rig.in().config_error = "config/robot.toml: unknown key 'safety.stale_periods'";
  rig.Step();  // t = 1 s: the supervisor starts counting
  rig.Silence("SCAN");
  rig.Silence("MEGA_STATE");
  rig.Run(11.5);
  rig.in().inputs[0].last_publish_us = rig.now() - 800'000;  // SCAN: 0.8 s old at the arm
  const core::TimeUs mega_last = rig.in().inputs[2].last_publish_us;
  const SupervisorVerdict v = rig.Arm();
  const double mega_age_s = core::ToSeconds(rig.now() - mega_last);
  char link[120];
  std::snprintf(link, sizeof(link), "link down: MEGA_STATE silent for %.2f s (nominal 100.0 Hz)",
                mega_age_s);
  EXPECT_FALSE(v.ready);
  EXPECT_FALSE(v.armed);
  EXPECT_THAT(
      v.readiness,
      ElementsAre("config invalid: config/robot.toml: unknown key 'safety.stale_periods'",
                  "firmware version 0.1.0, protocol 2; host expects protocol 1", link,
                  "lidar lost: SCAN silent for 0.80 s (nominal 7.0 Hz)", "EKF not converged",
                  "no GNSS fix for 12 s", "battery low: 21.2 V < 21.6 V"));
  EXPECT_EQ(v.arm_refused,
            "arm refused: config invalid: config/robot.toml: unknown key 'safety.stale_periods'");
}

TEST(SupervisorTest, NoHelloAndOldFirmwareAreNotReady) {
  Rig rig;
  rig.in().firmware.hello_received = false;
  EXPECT_THAT(rig.Arm().readiness,
              ElementsAre("firmware version unknown: no Hello from the firmware"));
  rig.in().firmware = {true, 1, 0, 0, 9, 0, 0};
  EXPECT_THAT(rig.Arm().readiness, ElementsAre("firmware version 0.0.9 older than 0.1.0 required"));
  rig.in().firmware.version_minor = 1;
  EXPECT_TRUE(rig.Arm().armed);
}

struct FaultCase {
  const char* name;
  std::function<void(Rig&)> inject;
  double run_s;  // after injection
  Fault fault;
  Action action;
  std::string reason;  // the verdict's first reason, exactly (or its start when prefix)
  bool prefix = false;
};

class EachFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(EachFault, LeadsToItsActionAndReadableReason) {
  const FaultCase& c = GetParam();
  Rig rig;
  ASSERT_TRUE(rig.Arm().drive_allowed);
  rig.Run(1.0);
  c.inject(rig);
  const SupervisorVerdict v = rig.Run(c.run_s);
  EXPECT_EQ(v.action, c.action) << ActionName(v.action);
  EXPECT_THAT(v.active, Contains(c.fault));
  ASSERT_FALSE(v.reasons.empty());
  if (c.prefix) {
    EXPECT_THAT(v.reason, StartsWith(c.reason));
  } else {
    EXPECT_EQ(v.reason, c.reason);
  }
  const bool drives =
      c.action == Action::kNone || c.action == Action::kCreep || c.action == Action::kReturnToStart;
  EXPECT_EQ(v.drive_allowed, drives);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, !drives ? 0.0 : (c.action == Action::kCreep ? 0.3 : 1.5));
  EXPECT_EQ(v.return_to_start, c.action == Action::kReturnToStart);
}

INSTANTIATE_TEST_SUITE_P(
    Supervisor, EachFault,
    ::testing::Values(
        FaultCase{"estop",
                  [](Rig& r) {
                    r.in().estop_engaged = true;
                    r.in().estop_source = "pendant";
                  },
                  0.01, Fault::kEstop, Action::kStop, "e-stop engaged by pendant"},
        FaultCase{"config", [](Rig& r) { r.in().config_error = "safety.max_speed_mps > 10"; }, 0.01,
                  Fault::kConfigInvalid, Action::kStop,
                  "config invalid: safety.max_speed_mps > 10"},
        FaultCase{"task", [](Rig& r) { r.in().stopped_tasks = {"icp_odometry"}; }, 0.01,
                  Fault::kTaskStopped, Action::kStop, "task icp_odometry stopped running"},
        FaultCase{"bump",
                  [](Rig& r) {
                    r.in().firmware.state = 3;
                    r.in().firmware.faults = 1 << 0;
                  },
                  0.01, Fault::kBumpIr, Action::kStop, "firmware stop latched: bump"},
        FaultCase{"ir",
                  [](Rig& r) {
                    r.in().firmware.state = 3;
                    r.in().firmware.faults = 1 << 2;
                  },
                  0.01, Fault::kBumpIr, Action::kStop, "firmware stop latched: IR centre"},
        FaultCase{"servo", [](Rig& r) { r.in().firmware.faults = 1 << 6; }, 0.2,
                  Fault::kFirmwareFault, Action::kStop, "firmware fault: steering servo"},
        FaultCase{"battery_critical", [](Rig& r) { r.in().battery_main_v = 20.5; }, 2.1,
                  Fault::kBatteryCritical, Action::kStop, "battery critical: 20.5 V < 21.0 V"},
        FaultCase{"link_silent", [](Rig& r) { r.Silence("MEGA_STATE"); }, 0.5, Fault::kLinkLoss,
                  Action::kWait, "link down: MEGA_STATE silent for 0.50 s (nominal 100.0 Hz)"},
        FaultCase{"firmware_failsafe", [](Rig& r) { r.in().firmware.state = 2; }, 0.01,
                  Fault::kLinkLoss, Action::kWait,
                  "link down: firmware in FAILSAFE (no drive command within its timeout)"},
        FaultCase{"stuck", [](Rig& r) { r.in().measured_speed_mps = 0.0; }, 3.01, Fault::kStuck,
                  Action::kStop, "stuck: commanded 0.50 m/s, moving 0.00 m/s for 3.0 s"},
        FaultCase{"lidar", [](Rig& r) { r.Silence("SCAN"); }, 0.8, Fault::kLidarLoss, Action::kWait,
                  "lidar lost: SCAN silent for 0.80 s (nominal 7.0 Hz)"},
        FaultCase{"imu", [](Rig& r) { r.Silence("IMU"); }, 0.1, Fault::kInputLoss, Action::kWait,
                  "IMU silent for 0.10 s (nominal 100.0 Hz)"},
        FaultCase{"ekf_converged", [](Rig& r) { r.in().ekf.converged = false; }, 0.6,
                  Fault::kEkfUnhealthy, Action::kWait, "EKF not converged"},
        FaultCase{"ekf_std", [](Rig& r) { r.in().ekf.position_std_m = 2.5; }, 0.6,
                  Fault::kEkfUnhealthy, Action::kWait, "EKF position std 2.50 m > 1.00 m"},
        FaultCase{"camera", [](Rig& r) { r.Silence("CAMERA"); }, 0.8, Fault::kCameraLoss,
                  Action::kCreep, "camera lost: CAMERA silent for", true},
        FaultCase{"gnss_lost",
                  [](Rig& r) {
                    r.in().gnss = {0, 0, -1.0};
                  },
                  3.0, Fault::kGnssLoss, Action::kCreep, "no GNSS fix for 3 s"},
        FaultCase{"gnss_channel", [](Rig& r) { r.Silence("GNSS_FIX"); }, 4.0, Fault::kGnssLoss,
                  Action::kCreep, "no GNSS fix for 3 s"},  // silent after 3 periods (0.6 s)
        FaultCase{"gnss_sats", [](Rig& r) { r.in().gnss.sats_used = 3; }, 2.2, Fault::kGnssLoss,
                  Action::kCreep, "GNSS fix weak: 3 satellites < 5 for 2 s"},
        FaultCase{"gnss_hdop", [](Rig& r) { r.in().gnss.hdop = 4.2; }, 2.2, Fault::kGnssLoss,
                  Action::kCreep, "GNSS fix weak: HDOP 4.2 > 3.0 for 2 s"},
        FaultCase{"battery_low", [](Rig& r) { r.in().battery_main_v = 21.2; }, 5.1,
                  Fault::kBatteryLow, Action::kReturnToStart, "battery low: 21.2 V < 21.6 V"}),
    [](const ::testing::TestParamInfo<FaultCase>& p) { return std::string(p.param.name); });

TEST(SupervisorTest, FaultsDoNotActBeforeTheirRaiseTime) {
  Rig rig;
  rig.Arm();
  rig.in().battery_main_v = 21.2;                 // low: raise after 5 s
  EXPECT_EQ(rig.Run(5.0).action, Action::kNone);  // first seen one step in: 4.99 s held
  EXPECT_EQ(rig.Run(0.01).action, Action::kReturnToStart);
  rig.in().measured_speed_mps = 0.0;  // stuck: 3 s
  EXPECT_EQ(rig.Run(3.0).action, Action::kReturnToStart);
  EXPECT_EQ(rig.Run(0.01).action, Action::kStop);
}

TEST(SupervisorTest, BriefGlitchesDoNotFlipTheAction) {
  Rig rig;
  rig.Arm();
  // GNSS drops for 1.5 s at a time (raise after 2 s): never CREEP.
  for (int i = 0; i < 5; ++i) {
    rig.in().gnss.fix_quality = 0;
    for (int k = 0; k < 150; ++k) EXPECT_EQ(rig.Run(0.01).action, Action::kNone);
    rig.in().gnss.fix_quality = 1;
    EXPECT_EQ(rig.Run(0.5).action, Action::kNone);
  }
  // A real loss: CREEP at 2 s.
  rig.in().gnss.fix_quality = 0;
  EXPECT_EQ(rig.Run(2.0).action, Action::kNone);
  SupervisorVerdict v = rig.Run(0.01);
  EXPECT_EQ(v.action, Action::kCreep);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 0.3);
  // The fix flickers back for 3 s at a time (clear after 5 s): stays CREEP.
  for (int i = 0; i < 3; ++i) {
    rig.in().gnss.fix_quality = 1;
    for (int k = 0; k < 300; ++k) EXPECT_EQ(rig.Run(0.01).action, Action::kCreep);
    rig.in().gnss.fix_quality = 0;
    EXPECT_EQ(rig.Run(0.2).action, Action::kCreep);
  }
  rig.in().gnss.fix_quality = 1;
  EXPECT_EQ(rig.Run(5.0).action, Action::kCreep);
  v = rig.Run(0.01);
  EXPECT_EQ(v.action, Action::kNone);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 1.5);
}

TEST(SupervisorTest, WaitResumesByItselfOnceCleared) {
  Rig rig;
  rig.Arm();
  rig.Silence("SCAN");
  EXPECT_EQ(rig.Run(1.0).action, Action::kWait);
  rig.Revive("SCAN");
  EXPECT_EQ(rig.Run(1.0).action, Action::kWait);  // clear after 1 s
  const SupervisorVerdict v = rig.Run(0.01);
  EXPECT_TRUE(v.drive_allowed);
  EXPECT_EQ(v.reason, "");
}

TEST(SupervisorTest, BumpStopLatchesUntilGoneAndResumed) {
  Rig rig;
  rig.Arm();
  rig.in().firmware.state = 3;
  rig.in().firmware.faults = 1 << 0;
  EXPECT_EQ(rig.Run(0.1).action, Action::kStop);
  // The firmware needs the host's clear: asked for on resume while it is latched.
  SupervisorVerdict v = rig.Resume();
  EXPECT_TRUE(v.clear_firmware_latch);
  EXPECT_EQ(v.action, Action::kStop);
  rig.in().firmware.state = 0;
  rig.in().firmware.faults = 0;
  v = rig.Run(0.2);
  EXPECT_EQ(v.action, Action::kStop);
  EXPECT_FALSE(v.clear_firmware_latch);
  v = rig.Run(0.01);  // clear after 0.2 s, within the resume's 5 s
  EXPECT_TRUE(v.drive_allowed) << v.reason;
}

TEST(SupervisorTest, StopStaysLatchedWithoutResumeAndResumeExpires) {
  Rig rig;
  rig.Arm();
  rig.in().estop_engaged = true;
  rig.in().estop_source = "laptop:alice";
  EXPECT_EQ(rig.Step().reason, "e-stop engaged by laptop:alice");
  rig.Resume();  // acknowledged early; released too late for it
  rig.Run(6.0);
  rig.in().estop_engaged = false;
  SupervisorVerdict v = rig.Run(60.0);
  EXPECT_EQ(v.action, Action::kStop);
  EXPECT_FALSE(v.drive_allowed);
  EXPECT_EQ(v.reason, "e-stop engaged by laptop:alice (gone; resume to drive)");
  v = rig.Resume();
  EXPECT_TRUE(v.drive_allowed);
}

TEST(SupervisorTest, MostRestrictiveActionWinsAndEveryReasonIsListed) {
  Rig rig;
  rig.Arm();
  rig.Silence("CAMERA");
  rig.in().battery_main_v = 21.2;
  SupervisorVerdict v = rig.Run(5.1);
  EXPECT_EQ(v.action, Action::kReturnToStart);
  EXPECT_TRUE(v.return_to_start);
  EXPECT_DOUBLE_EQ(v.speed_limit_mps, 0.3);  // the camera's CREEP still limits
  EXPECT_THAT(v.active, ElementsAre(Fault::kBatteryLow, Fault::kCameraLoss));
  rig.in().stopped_tasks = {"lidar_driver", "gnss_driver"};
  v = rig.Step();
  EXPECT_EQ(v.action, Action::kStop);
  EXPECT_EQ(v.reason, "tasks lidar_driver, gnss_driver stopped running");
  EXPECT_EQ(v.reasons.size(), 3u);
  EXPECT_THAT(v.reasons[1], StartsWith("battery low"));
  EXPECT_THAT(v.reasons[2], StartsWith("camera lost"));
}

TEST(SupervisorTest, DisabledPolicySkipsTheCheckEverywhere) {
  SupervisorOptions o;
  o.ekf_unhealthy.action = Action::kNone;  // before the localization issue fills the EKF
  Rig rig(o);
  rig.in().ekf = {};
  SupervisorVerdict v = rig.Arm();
  EXPECT_TRUE(v.ready);
  EXPECT_TRUE(v.drive_allowed);
  EXPECT_TRUE(rig.Run(5.0).drive_allowed);
}

TEST(SupervisorTest, AutoArmArmsWhenReady) {
  SupervisorOptions o;
  o.auto_arm = true;
  Rig rig(o);
  rig.in().firmware.hello_received = false;
  EXPECT_FALSE(rig.Step().armed);
  rig.in().firmware.hello_received = true;
  EXPECT_TRUE(rig.Step().drive_allowed);
}

TEST(SupervisorTest, UnknownBatteryAndSpeedSkipThoseChecks) {
  Rig rig;
  rig.Arm();
  rig.in().battery_main_v = std::numeric_limits<double>::quiet_NaN();
  rig.in().measured_speed_mps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(rig.Run(10.0).drive_allowed);
}

TEST(SupervisorTest, TimeGoingBackwardsIsCountedAndHeld) {
  Rig rig;
  rig.Arm();
  rig.in().now_us = 0;
  SupervisorInputs in = rig.in();
  for (InputHealth& h : in.inputs) h.last_publish_us = 0;
  rig.sup().Step(in);
  EXPECT_EQ(rig.sup().time_regressions(), 1);
}

TEST(SupervisorTest, APauseWaitsUntilUnpaused) {
  Rig rig;
  ASSERT_TRUE(rig.Arm().drive_allowed);
  rig.in().requests.pause = true;
  SupervisorVerdict v = rig.Step();
  EXPECT_FALSE(v.drive_allowed);
  EXPECT_EQ(v.action, Action::kWait);
  ASSERT_EQ(v.active.size(), 1u);
  EXPECT_EQ(v.active[0], Fault::kPaused);
  EXPECT_STREQ(FaultName(Fault::kPaused), "PAUSED");
  EXPECT_EQ(v.reason, "paused by the operator (unpause to go on)");
  EXPECT_FALSE(rig.Run(60.0).drive_allowed);  // held, however long
  EXPECT_TRUE(v.armed);
  rig.in().requests.unpause = true;
  EXPECT_TRUE(rig.Step().drive_allowed);
}

TEST(SupervisorTest, OptionsValidateSaysWhatIsWrong) {
  EXPECT_TRUE(SupervisorOptions{}.Validate().ok());
  SupervisorOptions o;
  o.creep_speed_mps = 2.0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("creep_speed_mps"));
  o = {};
  o.battery_low_v = 20.0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("battery_low_v > battery_critical_v"));
  o = {};
  o.gnss_loss.raise_after_s = -1;
  EXPECT_THAT(o.Validate().message(), HasSubstr("GNSS_LOSS"));
  o = {};
  o.inputs.stale_after_periods = 1.0;
  EXPECT_FALSE(Supervisor::Create(o).ok());
}

}  // namespace
}  // namespace autopilot::safety
